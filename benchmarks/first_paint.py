"""A newcomer's measure: how long a first page takes to be usable, in headless Chromium, for
several servers side by side in one run (their pages opened in turn, so the machine's drift
falls on all alike).

    python benchmarks/first_paint.py [--pages 8] [--compare REV ...] [--query "kappa=0.9"]
                                     [--output benchmarks/first_paint.json]

Servers measured: ``this checkout`` (``vibring serve`` as shipped) and, with ``--compare REV``
(repeatable), the explorer at git revision ``REV`` (a temporary worktree).

For each page, a fresh browser context at 1600×1000 (nothing cached) opens the link and the
page is timed from navigation to:

* ``first_byte_s``: the server's answer to ``GET /`` (it builds the session's page first);
* ``scripts_s``: the page's scripts loaded and run (``DOMContentLoaded``);
* ``painted_s``: the frame in which the headline is first laid out, in the page (the paint
  follows it at once): what a user sees;
* ``headline_s``: Playwright sees the headline's peak FT (``#peak-ft`` visible): the page
  answers a test script (it can lag ``painted_s`` while the browser draws the plots);
* ``drawn_s``: every plot and the design map drawn (:func:`app.headless.wait_for_render`);

and the page's Bokeh models are counted in the first document the browser builds, before any
update reaches it (``models``: what the first paint draws; later parts follow it); once it is
drawn, what it fetched: ``requests`` and ``fetched_mb`` (the decoded bodies of the page and
every resource, from the browser's resource timing).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from room import browser_for, servers_side_by_side  # noqa: E402

TIMING = """() => {
    const n = performance.getEntriesByType('navigation')[0];
    return [n.responseStart / 1e3, n.domContentLoadedEventEnd / 1e3, window.__vibringFirst,
            window.__vibringHeadline / 1e3];
}"""
#: Counts the models of the first document the page builds (as tests/test_browser.py does),
#: and notes the frame in which the headline is first laid out, just before it is painted
#: (``requestAnimationFrame`` runs before each paint): Playwright's own wait for it can lag by
#: a second or more while the browser's main thread draws the plots.
FIRST_DOCUMENT = """
window.__vibringFirst = null
window.__vibringHeadline = null
const poll = setInterval(() => {
  const d = window.Bokeh && window.Bokeh.documents && window.Bokeh.documents[0]
  if (d) { window.__vibringFirst = d._all_models.size; clearInterval(poll) }
}, 1)
const find = (root) => {
  for (const e of root.querySelectorAll('*')) {
    if (e.id === 'peak-ft') return e
    if (e.shadowRoot) { const f = find(e.shadowRoot); if (f) return f }
  }
  return null
}
const frame = () => {
  const h = document.body ? find(document) : null
  if (h && h.getBoundingClientRect().height > 0) window.__vibringHeadline = performance.now()
  else requestAnimationFrame(frame)
}
requestAnimationFrame(frame)
"""

FETCHED = """() => {
    const all = [...performance.getEntriesByType('navigation'),
                 ...performance.getEntriesByType('resource')];
    return [all.length, all.reduce((s, e) => s + (e.decodedBodySize || 0), 0)];
}"""


def open_page(browser, url: str) -> dict:
    """One page from a fresh context, timed (see the module's docstring)."""
    from app.headless import wait_for_render

    context = browser.new_context(viewport={"width": 1600, "height": 1000})
    try:
        page = context.new_page()
        page.add_init_script(FIRST_DOCUMENT)
        started = time.perf_counter()
        page.goto(url, wait_until="commit")
        page.wait_for_selector("#peak-ft", state="visible", timeout=120_000)
        headline = time.perf_counter() - started
        first_byte, scripts, models, painted = page.evaluate(TIMING)
        wait_for_render(page, timeout_ms=120_000, whole_page=False)
        drawn = time.perf_counter() - started
        requests, fetched = page.evaluate(FETCHED)
    finally:
        context.close()
    return {"first_byte_s": first_byte, "scripts_s": scripts, "painted_s": painted,
            "headline_s": headline, "drawn_s": drawn, "models": models,
            "requests": requests, "fetched_mb": fetched / 2 ** 20}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--pages", type=int, default=8)
    parser.add_argument("--compare", metavar="REV", action="append", default=[])
    parser.add_argument("--query", default="", help="the link's query, e.g. kappa=0.9")
    parser.add_argument("--output", type=Path, default=ROOT / "benchmarks" / "first_paint.json")
    args = parser.parse_args(argv)
    if args.pages < 1:
        parser.error(f"--pages must be in [1, inf); got {args.pages}")
    with contextlib.ExitStack() as stack:
        urls = {name: url + (f"?{args.query}" if args.query else "")
                for name, (url, _) in servers_side_by_side(stack, args.compare).items()}
        browser = browser_for(stack)
        for url in urls.values():  # warm: imports, caches, the first page of each
            open_page(browser, url)
        pages = {name: [] for name in urls}
        for _ in range(args.pages):
            for name, url in urls.items():
                pages[name].append(open_page(browser, url))
    result = {"pages": args.pages, "query": args.query, "servers": {}}
    for name, runs in pages.items():
        summary = {key: statistics.median(run[key] for run in runs)
                   for key in ("first_byte_s", "scripts_s", "painted_s", "headline_s",
                               "drawn_s")}
        summary.update(headline_max_s=max(run["headline_s"] for run in runs),
                       models=runs[-1]["models"], requests=runs[-1]["requests"],
                       fetched_mb=round(runs[-1]["fetched_mb"], 2))
        result["servers"][name] = summary
    print(f"{'server':16} {'models':>7} {'first byte':>11} {'scripts':>8} {'painted':>8} "
          f"{'headline p50 / max [s]':>23} {'all drawn':>10} {'requests':>9} {'MB':>6}")
    for name, r in result["servers"].items():
        print(f"{name:16} {r['models']:7d} {r['first_byte_s']:11.2f} {r['scripts_s']:8.2f} "
              f"{r['painted_s']:8.2f} {r['headline_s']:14.2f} / {r['headline_max_s']:5.2f} "
              f"{r['drawn_s']:10.2f} {r['requests']:9d} {r['fetched_mb']:6.2f}")
    args.output.write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
