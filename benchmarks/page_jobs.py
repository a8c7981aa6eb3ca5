"""In-page work against the same work called directly (issue 28 #15): a tolerance run of
1000 builds from the Tolerances card, timed from the click to the yield line painted, for
several servers side by side in one run, beside ``vibring_core.tolerance`` itself.

    python benchmarks/page_jobs.py [--runs 5] [--compare REV ...]
                                   [--output benchmarks/page_jobs.json]

Servers measured: ``this checkout`` (``vibring serve`` as shipped) and, with ``--compare REV``
(repeatable), the explorer at git revision ``REV`` (a temporary worktree). Each run is a fresh
page at 1600×1000 with C = 1.6 µF, the spreads C ±5 % and κ ±2 % (normal), 1000 builds:

* ``page_s``: the click on "Show band and yield" to ``#yield`` painted;
* ``direct_s``: the same ``tolerance(...)`` called in this process (no page), for scale.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from room import serve_process, worktree  # noqa: E402

SPREADS = {"capacitance": ("normal", 0.05), "kappa": ("normal", 0.02)}
BUILDS = 1000


def page_run(browser, url: str) -> float:
    """One tolerance run from a fresh page: seconds from the click to the yield painted."""
    from app.headless import wait_for_render

    context = browser.new_context(viewport={"width": 1600, "height": 1000})
    try:
        page = context.new_page()
        page.goto(url + "?capacitance=1.6e-06")
        wait_for_render(page, timeout_ms=120_000)
        page.get_by_text("Tolerances", exact=True).click()
        for name, width in (("C width [%]", "5"), ("κ width [%]", "2")):
            box = page.get_by_role("textbox", name=name)
            box.fill(width)
            box.press("Enter")
        page.wait_for_timeout(1500)  # the page at rest (the spreads' own updates done)
        started = time.perf_counter()
        page.get_by_role("button", name="Show band and yield").click()
        page.wait_for_selector("#yield", state="visible", timeout=120_000)
        return time.perf_counter() - started
    finally:
        context.close()


def direct_run() -> float:
    from vibring_core import Design, tolerance

    started = time.perf_counter()
    tolerance(Design(capacitance=1.6e-6), SPREADS, n=BUILDS, seed=0)
    return time.perf_counter() - started


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--compare", metavar="REV", action="append", default=[])
    parser.add_argument("--output", type=Path, default=ROOT / "benchmarks" / "page_jobs.json")
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error(f"--runs must be in [1, inf); got {args.runs}")
    from playwright.sync_api import sync_playwright

    from app.headless import launch, wait_until_live

    with contextlib.ExitStack() as stack:
        trees = {"this checkout": ROOT}
        for rev in args.compare:
            trees[rev] = worktree(stack, rev)
        urls = {}
        for name, cwd in trees.items():
            env = {**os.environ, "PYTHONPATH": str(cwd)}
            url, _, _ = serve_process(stack, ("--max-builds-per-client", "100000"), cwd=cwd,
                                      env=env)
            wait_until_live(url + "liveness", timeout=60)
            urls[name] = url
        playwright = stack.enter_context(sync_playwright())
        browser = launch(playwright)
        stack.callback(browser.close)
        direct_run()  # warm
        for url in urls.values():
            page_run(browser, url)  # warm: imports, caches
        runs = {name: [] for name in urls}
        direct = []
        for _ in range(args.runs):  # interleaved: the machine's drift falls on all alike
            direct.append(direct_run())
            for name, url in urls.items():
                runs[name].append(page_run(browser, url))
    result = {"runs": args.runs, "builds": BUILDS,
              "spreads": {k: list(v) for k, v in SPREADS.items()},
              "direct_s": {"p50": statistics.median(direct), "max": max(direct)},
              "servers": {name: {"page_s_p50": statistics.median(r), "page_s_max": max(r)}
                          for name, r in runs.items()}}
    print(f"direct tolerance(): {result['direct_s']['p50']:.2f} s (max "
          f"{result['direct_s']['max']:.2f})")
    for name, r in result["servers"].items():
        print(f"{name:16} click → yield painted p50 {r['page_s_p50']:.2f} s, max "
              f"{r['page_s_max']:.2f} s")
    args.output.write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
