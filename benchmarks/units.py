"""The units switch in the page: click to the page restated and painted, and what it costs the
slider, for several servers side by side in one run.

    python benchmarks/units.py [--pages 4] [--compare REV ...]
                               [--output benchmarks/units.json]

For each server (``this checkout``, and with ``--compare REV`` the explorer at that git
revision in a temporary worktree), ``--pages`` fresh pages at 1600×1000, interleaved:

* ``to_si_s``, ``back_s``: a click on "SI" ("engineering") to the page restated (the k_b
  control's label in the new unit and plot (e)'s axis) and painted, two animation frames
  after; this checkout only (a revision without the switch has none);
* ``kappa_ms``: κ arrow key → headline and plots repainted (p50 of 30 presses) on a fresh
  page in engineering units, every server; ``kappa_si_ms``: the same after the switch to SI.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from overlays import FRAMES, kappa_presses  # noqa: E402
from room import pages_side_by_side  # noqa: E402

AXIS = ("l => Bokeh.documents[0].get_model_by_name('plot_stiffness').left[0].axis_label"
        " === l")


def page_run(browser, url: str) -> dict:
    from app.headless import wait_for_render

    context = browser.new_context(viewport={"width": 1600, "height": 1000})
    page = context.new_page()
    out = {}
    try:
        page.goto(url)
        wait_for_render(page, timeout_ms=120_000, whole_page=False)
        page.wait_for_timeout(800)
        out["kappa_ms"] = kappa_presses(page)
        switch = page.get_by_role("button", name="SI", exact=True)
        if switch.count():
            for key, button, axis, label in (
                    ("to_si_s", "SI", "Re k [N/m]", "k_b, bearing stiffness [N/m]"),
                    ("back_s", "engineering", "Re k [N/µm]", "k_b, bearing stiffness [N/µm]")):
                page.wait_for_timeout(800)
                started = time.perf_counter()
                page.get_by_role("button", name=button, exact=True).click()
                page.wait_for_function(AXIS, arg=axis, timeout=60_000)
                page.get_by_text(label + ":").wait_for(timeout=60_000)
                page.evaluate(FRAMES)
                out[key] = time.perf_counter() - started
            page.get_by_role("button", name="SI", exact=True).click()
            page.wait_for_function(AXIS, arg="Re k [N/m]", timeout=60_000)
            page.wait_for_timeout(1500)
            out["kappa_si_ms"] = kappa_presses(page)
    finally:
        context.close()
    return out


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--pages", type=int, default=4)
    parser.add_argument("--compare", metavar="REV", action="append", default=[])
    parser.add_argument("--output", type=Path, default=ROOT / "benchmarks" / "units.json")
    args = parser.parse_args(argv)
    if args.pages < 1:
        parser.error(f"--pages must be in [1, inf); got {args.pages}")
    result = {"pages": args.pages,
              "servers": pages_side_by_side(args.compare, args.pages, page_run)}
    for name, r in result["servers"].items():
        line = f"{name:14} κ key p50 {r['kappa_ms']:.1f} ms"
        if "to_si_s" in r:
            line += (f"; to SI {r['to_si_s']:.2f} s, back {r['back_s']:.2f} s; κ key in SI "
                     f"{r['kappa_si_ms']:.1f} ms")
        print(line)
    args.output.write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
