"""In-page work against the same work called directly (issue 28 #15): a tolerance run of
1000 builds from the Tolerances card, timed from the click to the yield line painted, for
several servers side by side in one run, beside ``vibring_core.tolerance`` itself.

    python benchmarks/page_jobs.py [--runs 5] [--compare REV ...]
                                   [--output benchmarks/page_jobs.json]

Servers measured: ``this checkout`` (``vibring serve`` as shipped) and, with ``--compare REV``
(repeatable), the explorer at git revision ``REV`` (a temporary worktree). Each run is a fresh
page at 1600×1000 with C = 1.6 µF, the spreads C ±5 % and κ ±2 % (normal), 1000 builds:

* ``page_s``: the click on "Show band and yield" to ``#yield`` painted (both timed in the
  page, :data:`PAGE_CLOCKS`);
* ``direct_s``: the same ``tolerance(...)`` called in this process (no page), for scale;
* ``parts_ms`` (this checkout, whose server logs each slow job's trace with
  ``VIBRING_JOB_TIMES=1``): where the page's time went, on one wall clock: the click to the
  job handed to a worker (the browser's event, its round trip and the server's handling),
  waiting for a worker, the run, waiting for the session's thread, drawing, the answer's way
  to the browser (serialised, sent, received: its websocket frame that carries the yield),
  and the browser's work from that frame to the yield painted.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import re
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from room import browser_for, servers_side_by_side  # noqa: E402

SPREADS = {"capacitance": ("normal", 0.05), "kappa": ("normal", 0.02)}
BUILDS = 1000


#: In the page, before its scripts: the wall-clock time of the click, of each websocket frame
#: that carries the yield line, and of the yield painted: the first animation frame after the
#: click that finds ``#yield`` (in any shadow root) laid out with a size, plus one frame (its
#: paint). Timed in the page: Playwright's own wait for a selector retries on a back-off
#: (0, 20, 100, 100, 500 ms …), which rounded a page's time up by up to 0.5 s.
PAGE_CLOCKS = """
window.__vrYield = [];
window.__vrPainted = 0;
const vrFind = (root) => {
  const hit = root.querySelector && root.querySelector('#yield');
  if (hit && hit.getBoundingClientRect().width > 0) return true;
  for (const e of root.querySelectorAll ? root.querySelectorAll('*') : [])
    if (e.shadowRoot && vrFind(e.shadowRoot)) return true;
  return false;
};
window.__vrWatch = () => {
  window.__vrPainted = 0;
  const tick = () => {
    if (vrFind(document)) {
      requestAnimationFrame(() => { window.__vrPainted = Date.now(); });
      return;
    }
    requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
};
document.addEventListener('click', () => { window.__vrClick = Date.now(); }, true);
const Socket = window.WebSocket;
window.WebSocket = class extends Socket {
  constructor(...args) {
    super(...args);
    this.addEventListener('message', (event) => {
      if (typeof event.data === 'string' && event.data.includes('Yield:'))
        window.__vrYield.push(Date.now());
    });
  }
};
"""
TRACE = re.compile(r"tolerance: waited (\d+) ms for a worker, ran (\d+) ms, waited (\d+) ms for "
                   r"the session's thread, drew in (\d+) ms \(submitted at ([\d.]+)\)")


def parts(clicked: float, painted: float, frame: float | None, line: str) -> dict | None:
    """The run's parts [ms] from the browser's clocks [s] and the server's trace line."""
    m = TRACE.search(line)
    if m is None or frame is None:
        return None
    worker, ran, back, drew = (float(g) for g in m.groups()[:4])
    submitted = float(m.group(5))
    drawn = submitted + (worker + ran + back + drew) / 1e3
    return {"click to worker queue": 1e3 * (submitted - clicked), "waiting for a worker": worker,
            "run": ran, "waiting for the session's thread": back, "drawing": drew,
            "answer to the browser": 1e3 * (frame - drawn),
            "browser: frame to yield painted": 1e3 * (painted - frame)}


def page_run(browser, url: str, log: Path | None = None) -> tuple[float, dict | None]:
    """One tolerance run from a fresh page: seconds from the click to the yield painted, and
    (with the server's ``log``) where they went."""
    from app.headless import wait_for_render

    context = browser.new_context(viewport={"width": 1600, "height": 1000})
    try:
        context.add_init_script(PAGE_CLOCKS)
        page = context.new_page()
        page.goto(url + "?capacitance=1.6e-06")
        wait_for_render(page, timeout_ms=120_000, whole_page=False)
        page.get_by_text("Tolerances", exact=True).click()
        for name, width in (("C width [%]", "5"), ("κ width [%]", "2")):
            box = page.get_by_role("textbox", name=name)
            box.fill(width)
            box.press("Enter")
        page.wait_for_timeout(1500)  # the page at rest (the spreads' own updates done)
        seen = log.read_text().count("tolerance: waited") if log else 0
        page.evaluate("() => window.__vrWatch()")
        page.get_by_role("button", name="Show band and yield").click()
        page.wait_for_function("() => window.__vrPainted > 0", timeout=120_000)
        clicked, frames, painted_ms = page.evaluate(
            "() => [window.__vrClick, window.__vrYield, window.__vrPainted]")
        elapsed, painted = (painted_ms - clicked) / 1e3, painted_ms / 1e3
        if log is None:
            return elapsed, None
        for _ in range(50):  # the trace line is written just after the answer goes out
            lines = [x for x in log.read_text().splitlines() if "tolerance: waited" in x]
            if len(lines) > seen:
                break
            time.sleep(0.02)
        return elapsed, parts(clicked / 1e3, painted, frames[0] / 1e3 if frames else None,
                              lines[-1] if len(lines) > seen else "")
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
    with contextlib.ExitStack() as stack:
        served = servers_side_by_side(stack, args.compare, env={"VIBRING_JOB_TIMES": "1"})
        urls = {name: url for name, (url, _) in served.items()}
        logs = {name: log for name, (_, log) in served.items()}
        browser = browser_for(stack)
        direct_run()  # warm
        for url in urls.values():
            page_run(browser, url)  # warm: imports, caches
        runs = {name: [] for name in urls}
        breakdowns = []
        direct = []
        for _ in range(args.runs):  # interleaved: the machine's drift falls on all alike
            direct.append(direct_run())
            for name, url in urls.items():
                elapsed, where = page_run(browser, url, logs[name])
                runs[name].append(elapsed)
                if where is not None:
                    breakdowns.append(where)
    result = {"runs": args.runs, "builds": BUILDS,
              "spreads": {k: list(v) for k, v in SPREADS.items()},
              "direct_s": {"p50": statistics.median(direct), "max": max(direct)},
              "servers": {name: {"page_s_p50": statistics.median(r), "page_s_max": max(r)}
                          for name, r in runs.items()}}
    if breakdowns:
        result["this checkout parts_ms_p50"] = {
            k: statistics.median(b[k] for b in breakdowns) for k in breakdowns[0]}
    print(f"direct tolerance(): {result['direct_s']['p50']:.2f} s (max "
          f"{result['direct_s']['max']:.2f})")
    for name, r in result["servers"].items():
        print(f"{name:16} click → yield painted p50 {r['page_s_p50']:.2f} s, max "
              f"{r['page_s_max']:.2f} s")
    for part, ms in result.get("this checkout parts_ms_p50", {}).items():
        print(f"  {part:36} {ms:7.0f} ms (p50)")
    args.output.write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
