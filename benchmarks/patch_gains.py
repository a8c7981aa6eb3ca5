"""What a workaround of ``app.patches`` buys on the server-side update of a κ step: the same
page, the same steps, with the workaround on and off in interleaved rounds (one process, so
the machine's drift falls on both alike).

    python benchmarks/patch_gains.py [--steps 200] [--rounds 7]
                                     [--output benchmarks/patch_gains.json]

A step is what the server does for one browser change of the κ slider: Panel's handling of
the event (``Syncable._process_events``), the explorer's update and every model change it
makes (Bokeh document events, as a session would send them). The document is a served
page's (``create_app`` under a Bokeh ``Document``), built once. Measured:

* ``lean property updates`` (workaround 9): a property update skips the design's
  stylesheet lookup unless ``stylesheets`` changed;
* ``no busy count`` (workaround 15): Panel counts no browser change in its process-wide busy
  list;
* ``LiveHTML`` (workaround 2): the headline's, checks' and numbers' HTML panes send only
  their text.

The docs' rule (docs/patches.md): a private-API workaround stays only if it buys at least
5 % of an update's or a join's cost, or mends a bug users see.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def page():
    """A served page's document and its κ slider's browser-facing part."""
    import panel as pn
    from bokeh.document import Document
    from panel.io.state import set_curdoc

    from app.ui.page import create_app

    doc = Document()
    with set_curdoc(doc):
        template = create_app()
        template.server_doc(doc)
    slider = template.explorer.controls.widgets["kappa"]
    part = next(w for w in slider.select(pn.widgets.FloatSlider) if w is not slider)
    return doc, part


def steps(doc, part, n: int) -> float:
    """Median seconds of ``n`` κ steps through Panel's browser-event path."""
    from panel.io.state import set_curdoc

    times = []
    with set_curdoc(doc):
        for i in range(n):
            value = 0.5 + 0.3 * ((i % 40) / 40)
            started = time.perf_counter()
            part._process_events({"value": value})
            times.append(time.perf_counter() - started)
    return statistics.median(times)


def toggles():
    """Each measured workaround → (turn on, turn off)."""
    from panel.reactive import Reactive, Syncable

    from app.patches import panel as panel_patches

    panel_patches.install_lean_property_updates()
    lean = Reactive._update_properties
    full = lean.vibring_original
    busy_default = Syncable.__dict__.get("_busy__ignore")
    panel_patches.install_no_busy_count()
    every = Syncable.__dict__["_busy__ignore"]

    def set_busy(value):
        def apply():
            Syncable._busy__ignore = value
        return apply

    def set_update(value):
        def apply():
            Reactive._update_properties = value
        return apply

    from app.patches import guard

    def live_html(on: bool):
        def apply():
            if on:
                guard.turned_off.pop("LiveHTML", None)
            else:  # consulted on every update: Panel's own HTML pane
                guard.turned_off["LiveHTML"] = "measured without it"
        return apply

    return {"lean property updates": (set_update(lean), set_update(full)),
            "no busy count": (set_busy(every), set_busy(busy_default)),
            "LiveHTML": (live_html(True), live_html(False))}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--output", type=Path, default=ROOT / "benchmarks" / "patch_gains.json")
    args = parser.parse_args(argv)

    doc, part = page()
    steps(doc, part, 40)  # warm up
    switches = toggles()
    for on, _ in switches.values():
        on()
    results = {}
    for name, (on, off) in switches.items():
        with_it, without = [], []
        for _ in range(args.rounds):
            on()
            with_it.append(steps(doc, part, args.steps))
            off()
            without.append(steps(doc, part, args.steps))
        on()
        a, b = statistics.median(with_it), statistics.median(without)
        results[name] = {"with_ms": round(a * 1e3, 3), "without_ms": round(b * 1e3, 3),
                         "gain_percent_of_update": round(100 * (b - a) / b, 1)}
    out = {"machine": f"{platform.machine()}, {platform.python_version()}",
           "steps": args.steps, "rounds": args.rounds, "workarounds": results}
    print(f"{'workaround':<24} {'with [ms]':>10} {'without [ms]':>13} {'gain':>7}")
    for name, r in results.items():
        print(f"{name:<24} {r['with_ms']:>10.3f} {r['without_ms']:>13.3f} "
              f"{r['gain_percent_of_update']:>6.1f} %")
    args.output.write_text(json.dumps(out, indent=2) + "\n")
    return out


if __name__ == "__main__":
    main()
