"""Overlays in the page: "Pin as reference" (a line on each of the five plots) and its
clearing, click to painted in headless Chromium, and what a hidden overlay costs the slider,
for several servers side by side in one run.

    python benchmarks/overlays.py [--pages 4] [--compare REV ...]
                                  [--output benchmarks/overlays.json]

For each server (``this checkout``, and with ``--compare REV`` the explorer at that git
revision in a temporary worktree), ``--pages`` fresh pages at 1600×1000, interleaved:

* ``first_pin_s``, ``clear_s``, ``pin_again_s``: the click to the plots painted with the
  pinned line shown (or gone), two animation frames after the last change;
* ``kappa_fresh_ms`` and ``kappa_after_pin_ms``: κ arrow key → headline and plots repainted
  (p50 of 30 presses), on a fresh page and after a pin and its clearing (hidden lines).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from room import pages_side_by_side  # noqa: E402
from run import kappa_latencies  # noqa: E402

FRAMES = "() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))"
SHOWN = ("n => Bokeh.documents[0].get_model_by_name('plot_ft').renderers"
         ".filter(r => r.visible).length === n")


def kappa_presses(page, presses: int = 30) -> float:
    """p50 [ms] of κ arrow key → headline and plots repainted (5 warm-up presses dropped)."""
    return statistics.median(kappa_latencies(page, presses))


def page_run(browser, url: str) -> dict:
    from app.headless import wait_for_render

    def fresh():
        context = browser.new_context(viewport={"width": 1600, "height": 1000})
        page = context.new_page()
        page.goto(url)
        wait_for_render(page, timeout_ms=120_000, whole_page=False)
        page.wait_for_timeout(800)
        return context, page

    def click(page, button: str, shown: int) -> float:
        started = time.perf_counter()
        page.get_by_role("button", name=button).click()
        page.wait_for_function(SHOWN, arg=shown, timeout=60_000)
        page.evaluate(FRAMES)
        return time.perf_counter() - started

    out = {}
    context, page = fresh()
    try:
        n = page.evaluate("() => Bokeh.documents[0].get_model_by_name('plot_ft').renderers"
                          ".filter(r => r.visible).length")
        out["first_pin_s"] = click(page, "Pin as reference", n + 1)
        page.wait_for_timeout(800)
        out["clear_s"] = click(page, "Clear reference", n)
        page.wait_for_timeout(800)
        out["pin_again_s"] = click(page, "Pin as reference", n + 1)
        page.get_by_role("button", name="Clear reference").click()
        page.wait_for_timeout(1500)
        out["kappa_after_pin_ms"] = kappa_presses(page)
    finally:
        context.close()
    context, page = fresh()
    try:
        out["kappa_fresh_ms"] = kappa_presses(page)
    finally:
        context.close()
    return out


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--pages", type=int, default=4)
    parser.add_argument("--compare", metavar="REV", action="append", default=[])
    parser.add_argument("--output", type=Path, default=ROOT / "benchmarks" / "overlays.json")
    args = parser.parse_args(argv)
    if args.pages < 1:
        parser.error(f"--pages must be in [1, inf); got {args.pages}")
    result = {"pages": args.pages,
              "servers": pages_side_by_side(args.compare, args.pages, page_run)}
    for name, r in result["servers"].items():
        print(f"{name:14} first pin {r['first_pin_s']:.2f} s, clear {r['clear_s']:.2f} s, "
              f"pin again {r['pin_again_s']:.2f} s; κ key p50 {r['kappa_fresh_ms']:.1f} ms "
              f"fresh, {r['kappa_after_pin_ms']:.1f} ms after a pin and its clearing")
    args.output.write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
