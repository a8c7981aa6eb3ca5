"""One user's κ arrow key → headline and plots repainted, this checkout against git
revisions and the framework floor (``benchmarks/floor_app.py``, a bare Panel app), side by
side in one run: a fresh page of each server in turn, ``--rounds`` times, each page drawn
whole and rested 0.5 s, then ``--presses`` measured presses (after 5 dropped), ``--gap-ms``
apart (default 40; :func:`run.kappa_latencies`). The servers' ratios to the floor are of the
p50s. Presses 40 ms apart are a hand on the key; 150 ms apart, as ``room.py``'s page, are
where Nagle's algorithm on a server's socket showed (``app.serve.websocket``).

    python benchmarks/paint.py [--compare REV ...] [--rounds 4] [--presses 15] [--gap-ms 40]
                               [--output benchmarks/paint.json]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from room import browser_for, servers_side_by_side  # noqa: E402
from run import _start, _stop, kappa_latencies, stats  # noqa: E402


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--compare", nargs="*", default=[], metavar="REV")
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--presses", type=int, default=15)
    parser.add_argument("--gap-ms", type=float, default=40.0)
    parser.add_argument("--output", default=str(ROOT / "benchmarks" / "paint.json"))
    args = parser.parse_args(argv)

    from app.headless import free_port, wait_for_render

    with contextlib.ExitStack() as stack:
        urls = {name: url for name, (url, _) in servers_side_by_side(stack, args.compare)
                .items()}
        port = free_port()
        floor = _start([sys.executable, str(ROOT / "benchmarks" / "floor_app.py"), str(port)],
                       port)
        stack.callback(_stop, floor)
        urls["floor"] = f"http://127.0.0.1:{port}/"
        browser = browser_for(stack)
        latencies: dict[str, list[float]] = {name: [] for name in urls}
        for _ in range(args.rounds):
            for name, url in urls.items():
                context = browser.new_context(viewport={"width": 1600, "height": 1000})
                page = context.new_page()
                page.goto(url)
                if name == "floor":
                    page.wait_for_selector("#peak-ft")
                else:
                    wait_for_render(page)
                page.wait_for_timeout(500)
                latencies[name] += [ms / 1e3 for ms in kappa_latencies(page, args.presses,
                                                             gap_ms=args.gap_ms)]
                context.close()
    results = {name: stats(v) for name, v in latencies.items()}
    for r in results.values():
        r["over_floor_p50"] = r["p50_ms"] / results["floor"]["p50_ms"]
    out = {"when": time.strftime("%Y-%m-%d %H:%M"), "commit": _commit(),
           "machine": {"python": platform.python_version(), "platform": platform.platform()},
           "rounds": args.rounds, "presses_a_page": args.presses, "gap_ms": args.gap_ms,
           "results": results}
    for name, r in results.items():
        print(f"{name:16s} p50 {r['p50_ms']:6.1f} ms  p95 {r['p95_ms']:6.1f} ms  "
              f"{r['over_floor_p50']:.2f}× the floor  (n {r['n']})")
    Path(args.output).write_text(json.dumps(out, indent=2) + "\n")
    return out


def _commit() -> str:
    return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, text=True,
                          capture_output=True).stdout.strip()


if __name__ == "__main__":
    main()
