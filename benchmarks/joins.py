"""What one join costs: a new page's session over Bokeh's protocol against ``vibring serve``,
one after another on a server where one other page stays open and moves κ (a room's first
user, and nothing else running), for several servers side by side in one run (their joins
interleaved, so the machine's drift falls on all alike).

    python benchmarks/joins.py [--joins 12] [--compare REV] [--link QUERY]
                               [--output benchmarks/joins.json]

``--link`` joins the page of a link (its query, e.g. ``shunt=resonant&capacitance=1.6e-6``:
a circuit whose map is computed on a worker thread, ~0.35 s here), every join the same link,
as a room opening a link that was shared.

Servers measured:

* ``this checkout``: ``vibring serve`` as shipped;
* ``validating each page``: the same with ``BOKEH_VALIDATE_DOC=true`` (Bokeh's own default,
  which the explorer's server switches off: ``app.serve.server.skip_document_validation``);
* with ``--compare REV``: the explorer at git revision ``REV`` (a temporary worktree), e.g.
  the commit before a change to the page.

For each: the page's model count, the join time as a protocol client sees it (median / max:
``pull_session`` and "document ready", the client of ``benchmarks/room.py``), and the
server's own CPU time per join (its ``/proc`` counters across the joins, so the client's
share of this machine's 2 cores is not counted), and how long the open page waited for its
κ updates sent while a page joined (from its request until it left, its rest built): how
long a join holds the process's other users.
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
#: the page, its "document ready" and its report of its first paint, reaches the server and
#: what follows the paint (the rest of the page, built a step at a time) is built and sent
#: before the page leaves.
READY_S = 1.5
#: The page that stays open moves κ this often [s], and waits for each answer.
MOVE_PERIOD_S = 0.1


def deliver_ready(loop) -> None:
    import asyncio

    loop.run_sync(lambda: asyncio.sleep(READY_S))


class OpenPage:
    """A page that stays open (on its own thread) and, while :attr:`moving` is set, moves κ
    every :data:`MOVE_PERIOD_S`, waiting for each new headline: what another user of the
    process sees while a page joins. ``answers`` holds ``(sent at [monotonic s], seconds to
    the answer)``."""

    def __init__(self, url: str, stop: threading.Event):
        from room import _headline, _kappa_slider

        self.answers: list[tuple[float, float]] = []
        #: Set: the page moves κ; clear: it stays still (while joins' CPU is counted).
        self.moving = threading.Event()
        joined = threading.Event()

        def run():
            session, _, loop, _ = join(url)
            slider, head = _kappa_slider(session.document), _headline(session.document)
            state = {"sent": None, "n": 0}

            def answered(attr, old, new):
                if state["sent"] is not None:
                    self.answers.append((state["sent"], time.monotonic() - state["sent"]))
                    state["sent"] = None

            head.on_change("text", answered)

            def move():
                if stop.is_set():
                    session.close()
                    return
                if state["sent"] is None and self.moving.is_set():
                    state["n"] += 1
                    state["sent"] = time.monotonic()
                    slider.value = (0.60, 0.61)[state["n"] % 2]
                loop.call_later(MOVE_PERIOD_S, move)

            joined.set()
            loop.call_later(0.5, move)
            session._connection.loop_until_closed()

        threading.Thread(target=run, daemon=True).start()
        if not joined.wait(120):
            raise RuntimeError(f"the page that stays open could not join {url}")

    def during(self, spans: list[tuple[float, float]]) -> list[tuple[float, float]]:
        """The answers to moves sent within one of ``spans`` (``(start, end)`` [s]): ``(sent
        after the span's start [s], seconds to the answer)``."""
        return [(sent - start, took) for sent, took in self.answers
                for start, end in spans if start <= sent <= end]


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--joins", type=int, default=12)
    parser.add_argument("--compare", metavar="REV")
    parser.add_argument("--link", metavar="QUERY", default="",
                        help="the joining pages open this link (its query string)")
    parser.add_argument("--output", type=Path, default=ROOT / "benchmarks" / "joins.json")
    args = parser.parse_args(argv)
    from urllib.parse import parse_qsl

    link = dict(parse_qsl(args.link.lstrip("?"), strict_parsing=True)) if args.link else None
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
                session, _, loop, _ = join(url, link)
                deliver_ready(loop)
                session.close()
        stop = threading.Event()
        stack.callback(stop.set)
        open_pages = {name: OpenPage(url, stop) for name, (url, _) in running.items()}
        seconds = {name: [] for name in running}
        spans = {name: [] for name in running}
        models = {}

        def joins(record: bool) -> None:
            for _ in range(args.joins):
                for name, (url, _) in running.items():
                    # Long enough for the last server's work after its join (its
                    # collection) to be done: it would slow this one's.
                    time.sleep(SETTLE_S)
                    started = time.monotonic()
                    session, took, loop, _ = join(url, link)
                    models[name] = len(session.document.models)  # at first paint
                    deliver_ready(loop)
                    session.close()
                    if record:
                        seconds[name].append(took)
                    else:
                        spans[name].append((started, time.monotonic()))

        cpu_start = {name: cpu_s(pid) for name, (_, pid) in running.items()}
        joins(record=True)
        time.sleep(6.0)  # the last sessions closed and collected (app.serve.memory: 3 s after)
        # all a server spent, its joins' collections included, over its joins (its idle
        # work in between, a check every second, is a few ms)
        cpu = {name: cpu_s(pid) - cpu_start[name] for name, (_, pid) in running.items()}
        # Then the same joins again with the open pages moving κ (their updates' CPU is not
        # the joins'): how long each waited for its answers while a page joined.
        for page in open_pages.values():
            page.moving.set()
        joins(record=False)
    result = {}
    for name in running:
        during = open_pages[name].during(spans[name])
        held = sorted(took for _, took in during)
        result[name] = {
            "models": models[name], "joins": args.joins, "link": args.link,
            "join_p50_s": statistics.median(seconds[name]), "join_max_s": max(seconds[name]),
            "server_cpu_per_join_s": cpu[name] / args.joins,
            "other_page_updates_during_joins": len(held),
            "other_page_update_p50_ms": 1e3 * statistics.median(held),
            "other_page_update_p95_ms": 1e3 * held[min(len(held) - 1, int(0.95 * len(held)))],
            "other_page_update_max_ms": 1e3 * held[-1],
            # the five longest waits: when the move was sent (after the join began) [s], and
            # how long it waited [ms]
            "other_page_slowest": [[round(after, 2), round(1e3 * took)] for after, took
                                   in sorted(during, key=lambda d: -d[1])[:5]]}
    print(f"{'server':24} {'models':>7} {'join p50 / max [s]':>20} {'server CPU / join [s]':>22}"
          f"  the open page's κ updates during joins, p50 / p95 / max [ms]")
    for name, r in result.items():
        print(f"{name:24} {r['models']:7d} {r['join_p50_s']:10.2f} / {r['join_max_s']:5.2f}"
              f" {r['server_cpu_per_join_s']:22.2f}  {r['other_page_update_p50_ms']:6.0f} / "
              f"{r['other_page_update_p95_ms']:4.0f} / {r['other_page_update_max_ms']:4.0f}"
              f" ({r['other_page_updates_during_joins']}; the slowest sent at "
              + ", ".join(f"{a:.2f} s: {ms} ms" for a, ms in r["other_page_slowest"]) + ")")
    args.output.write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
