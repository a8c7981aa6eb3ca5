"""What workaround 3 (BokehJS stylesheet writes) buys on one user's κ key → painted, in
Chromium: the same server, the same page, the fix's variants given to alternating pages.

    python benchmarks/browser_patch.py [--rounds 6] [--presses 15]
                                       [--output benchmarks/browser_patch.json]

One ``vibring serve`` runs with the fix not installed; each page is given one variant in the
browser after it is drawn (the steps measured are the page's updates, not its first paint):

* ``none``: BokehJS as it is;
* ``skip unchanged``: writes of a stylesheet's unchanged text skipped (workaround 3 up to
  e30c577);
* ``skip, positions after``: as landed (``app.patches.bokehjs``): the renderers' changed
  ``position`` sheets are also written in a task after the paint's.

Beside them, the framework floor (``benchmarks/floor_app.py``: one slider, one 2001-point
line, one text pane), for the issue's ratio. Each press is timed in the page from the key's
``keydown`` to two animation frames after the FT plot's data and the headline both changed
(``benchmarks/run.py``'s ``kappa_latencies``); 5 warm-up presses a page are dropped. The order of the
variants turns round every round.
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

#: Workaround 3 as it was up to e30c577: unchanged writes skipped, every other write at once.
SKIP_UNCHANGED_ONLY = """
const proto = Bokeh.require("core/dom").InlineStyleSheet.prototype
const update = proto._update
proto._update = function (css) { if (this.el.textContent !== css) update.call(this, css) }
"""


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--presses", type=int, default=15)
    parser.add_argument("--output", default=str(ROOT / "benchmarks" / "browser_patch.json"))
    args = parser.parse_args(argv)

    from playwright.sync_api import sync_playwright

    from app.headless import free_port, launch, wait_for_render
    from benchmarks.run import _start, _stop, kappa_latencies
    from app.patches.bokehjs import SKIP_UNCHANGED_STYLESHEET_WRITES

    variants = {"none": None, "skip unchanged": SKIP_UNCHANGED_ONLY,
                "skip, positions after": SKIP_UNCHANGED_STYLESHEET_WRITES}
    port, floor_port = free_port(), free_port()
    unfixed = ("import sys; import app.patches.bokehjs as b; b.install_stylesheet_fix = "
               "lambda doc: None; from app.cli import main; "
               f"sys.exit(main(['serve', '--port', '{port}']))")
    servers = [_start([sys.executable, "-c", unfixed], port),
               _start([sys.executable, str(ROOT / "benchmarks" / "floor_app.py"),
                      str(floor_port)], floor_port)]
    samples = {name: [] for name in [*variants, "floor"]}
    try:
        with sync_playwright() as pw:
            browser = launch(pw)
            for r in range(args.rounds):
                order = [*variants, "floor"]
                order = order if r % 2 == 0 else order[::-1]
                for name in order:
                    ctx = browser.new_context(viewport={"width": 1600, "height": 1000})
                    page = ctx.new_page()
                    if name == "floor":
                        page.goto(f"http://127.0.0.1:{floor_port}/")
                        page.wait_for_selector("#peak-ft")
                    else:
                        page.goto(f"http://127.0.0.1:{port}/")
                        wait_for_render(page)
                        if variants[name] is not None:
                            page.evaluate("(code) => { (new Function(code))() }",
                                          variants[name])
                    page.wait_for_timeout(800)
                    samples[name] += kappa_latencies(page, args.presses)
                    ctx.close()
                    time.sleep(1.5)  # the closed session's cleanup, outside the next page
            browser.close()
    finally:
        for proc in servers:
            _stop(proc)

    floor = statistics.median(samples["floor"])
    out = {"machine": {"python": platform.python_version(), "platform": platform.platform()},
           "rounds": args.rounds, "presses_per_page": args.presses, "variants": {}}
    print(f"{'κ key → painted':28s} {'p50 [ms]':>9s} {'p95 [ms]':>9s} {'× floor':>8s} {'n':>4s}")
    for name, values in samples.items():
        values = sorted(values)
        row = {"p50_ms": statistics.median(values),
               "p95_ms": values[int(0.95 * (len(values) - 1))], "n": len(values),
               "over_floor_p50": statistics.median(values) / floor}
        out["variants"][name] = row
        print(f"{name:28s} {row['p50_ms']:9.1f} {row['p95_ms']:9.1f} "
              f"{row['over_floor_p50']:8.2f} {row['n']:4d}")
    Path(args.output).write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
