"""What one join costs: a new page's session over Bokeh's protocol against ``vibring serve``,
one after another on a server where one other page stays open (a room's first user, and
nothing else running), for several servers side by side in one run (their joins
interleaved, so the machine's drift falls on all alike).

    python benchmarks/joins.py [--joins 12] [--compare REV] [--output benchmarks/joins.json]

Servers measured:

* ``this checkout``: ``vibring serve`` as shipped;
* ``validating each page``: the same with ``BOKEH_VALIDATE_DOC=true`` (Bokeh's own default,
  which the explorer's server switches off: ``app.serve.server.skip_document_validation``);
* with ``--compare REV``: the explorer at git revision ``REV`` (a temporary worktree), e.g.
  the commit before a change to the page.

For each: the page's model count, the join time as a protocol client sees it (median / max:
``pull_session`` and "document ready", the client of ``benchmarks/room.py``), and the
server's own CPU time per join (its ``/proc`` counters across the joins, so the client's
share of this machine's 2 cores is not counted).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from room import (_replace_with_json_walking_once, cpu_s, join,  # noqa: E402
                  serve_process, worktree)


def serve(stack: contextlib.ExitStack, cwd: Path, extra_env: dict,
          extra_args: tuple = ()) -> tuple[str, int]:
    """``vibring serve`` from the checkout at ``cwd``, live; its URL and PID."""
    from app.headless import wait_until_live

    env = {**os.environ, **extra_env, "PYTHONPATH": str(cwd)}
    url, pid, _ = serve_process(stack, ("--max-builds-per-client", "10000", *extra_args),
                                cwd=cwd, env=env)
    wait_until_live(url + "liveness", timeout=60)
    return url, pid


SETTLE_S = 2.5
#: The client's loop runs this long after a join [s]: what a browser does once it has drawn
#: the page, its "document ready", reaches the server before the page leaves (the server's
#: on-load work runs then, the next page built ahead among it). Without it, only the page
#: kept open ever said so, and only the first join of each server had a page built ahead.
READY_S = 0.3


def deliver_ready(loop) -> None:
    import asyncio

    loop.run_sync(lambda: asyncio.sleep(READY_S))


def stay_open(url: str, stop: threading.Event) -> None:
    """A page that stays open (answering the server's pings on its own thread) until
    ``stop`` is set; returns once it has joined."""
    joined = threading.Event()

    def run():
        session, _, loop, _ = join(url)
        joined.set()

        def check():
            if stop.is_set():
                session.close()
            else:
                loop.call_later(0.5, check)

        loop.call_later(0.5, check)
        session._connection.loop_until_closed()

    threading.Thread(target=run, daemon=True).start()
    if not joined.wait(120):
        raise RuntimeError(f"the page that stays open could not join {url}")


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--joins", type=int, default=12)
    parser.add_argument("--compare", metavar="REV")
    parser.add_argument("--output", type=Path, default=ROOT / "benchmarks" / "joins.json")
    args = parser.parse_args(argv)
    if args.joins < 1:
        parser.error(f"--joins must be in [1, inf); got {args.joins}")
    from bokeh.document import Document

    Document.replace_with_json = _replace_with_json_walking_once  # as room.py's users
    with contextlib.ExitStack() as stack:
        servers = {"this checkout": (ROOT, {}, ()),
                   "validating each page": (ROOT, {"BOKEH_VALIDATE_DOC": "true"}, ())}
        if args.compare:
            servers[args.compare] = (worktree(stack, args.compare), {}, ())
        running = {name: serve(stack, cwd, env, extra)
                   for name, (cwd, env, extra) in servers.items()}
        for url, _ in running.values():  # warm: imports, caches, first page
            for _ in range(2):
                session, _, loop, _ = join(url)
                deliver_ready(loop)
                session.close()
        stop = threading.Event()
        stack.callback(stop.set)
        for url, _ in running.values():
            stay_open(url, stop)
        seconds = {name: [] for name in running}
        models = {}
        cpu_start = {name: cpu_s(pid) for name, (_, pid) in running.items()}
        for _ in range(args.joins):
            for name, (url, _) in running.items():
                # Long enough for the last server's work after its join (its collection,
                # its next page's explorer) to be done: it would slow this one's.
                time.sleep(SETTLE_S)
                session, took, loop, _ = join(url)
                models[name] = len(session.document.models)
                deliver_ready(loop)
                session.close()
                seconds[name].append(took)
        time.sleep(6.0)  # the last sessions closed and collected (app.serve.memory: 3 s after)
        # all a server spent, its joins' collections included, over its joins (its idle
        # work in between, a check every second, is a few ms)
        cpu = {name: cpu_s(pid) - cpu_start[name] for name, (_, pid) in running.items()}
    result = {name: {"models": models[name], "joins": args.joins,
                     "join_p50_s": statistics.median(seconds[name]),
                     "join_max_s": max(seconds[name]),
                     "server_cpu_per_join_s": cpu[name] / args.joins}
              for name in running}
    print(f"{'server':24} {'models':>7} {'join p50 / max [s]':>20} {'server CPU / join [s]':>22}")
    for name, r in result.items():
        print(f"{name:24} {r['models']:7d} {r['join_p50_s']:10.2f} / {r['join_max_s']:5.2f}"
              f" {r['server_cpu_per_join_s']:22.2f}")
    args.output.write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
