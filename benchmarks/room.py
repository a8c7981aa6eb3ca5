"""A room full of users against one ``vibring serve`` (defaults): one real Chromium page
measured, a crowd of Bokeh protocol clients moving κ, and a user joining and leaving every
4 s; the server's memory before, with everyone, and 45 s after all have left. With
``--balanced``, the same again against two processes behind nginx (``docs/deploy/nginx.conf``,
one process per core), side by side in the one run.

    python benchmarks/room.py [--crowd 7] [--seconds 30] [--balanced | --only-balanced]
                               [--compare REV [--compare-first]] [--client-nagle]
                               [--output ...room.json]

The crowd are Bokeh protocol clients (``bokeh.client``: the page's own models, over the same
websocket protocol as a browser, without drawing, each frame sent at once as a browser sends
it: ``--client-nagle`` to keep Tornado's default), each in a process of its own: each moves
κ 4 times a second and waits for the new headline. The measured user is a real headless
Chromium page: κ arrow key → the Peak FT text changed and painted. Every figure comes from this one run, alone and under load
side by side.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import itertools
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import app.ui.explorer  # noqa: E402,F401  (the page's own component types, for the clients)

#: bokeh.client's message loop recurses once per message received (``_handle_messages`` →
#: ``_next`` → ``run`` → ``_handle_messages``): a protocol client answered quickly for 30 s
#: passes Python's default depth of 1000 and dies. Deep limits, and stacks to hold them.
sys.setrecursionlimit(200_000)
CLIENT_STACK_BYTES = 1024 * 1024 * 1024

MOVE_PERIOD_S = 0.25
STALL_S = 2.0
JOIN_PERIOD_S = 4.0
STAY_S = 2.0

KEY_JS = """
() => { window.__done = new Promise(resolve => {
  const doc = Bokeh.documents[0];
  const text = [...doc.all_models].find(m => typeof m.text === "string" && m.text.includes("peak-ft"));
  let t0 = null, done = false;
  window.addEventListener("keydown", () => { t0 = performance.now(); }, {capture: true, once: true});
  text.properties.text.change.connect(() => {
    if (t0 === null || done) return;
    done = true;
    requestAnimationFrame(() => requestAnimationFrame(() => resolve(performance.now() - t0)));
  });
}); }
"""


def stats(values: list[float]) -> dict:
    if not values:
        return {"n": 0}
    v = sorted(values)
    return {"n": len(v), "p50_ms": 1e3 * statistics.median(v),
            "p95_ms": 1e3 * v[min(len(v) - 1, int(0.95 * len(v)))], "max_ms": 1e3 * v[-1]}


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def cpu_s(pid: int) -> float:
    """CPU time (user + system) process ``pid`` has used [s]."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _replace_with_json_walking_once(self, doc_json) -> None:
    """Bokeh's ``Document.replace_with_json`` (what ``pull_session`` does with the page it
    receives) with each document's model graph walked once, not once per root: Bokeh's
    client re-walks all ~600 models as it adds each of the page's 6 roots, twice over (into
    a new document, then into the session's), ~0.2 s of a simulated user's CPU per join
    here, which a browser does not spend and which the server would compete with for the
    machine's 2 cores. The same models end in the same document."""
    from bokeh.core.serialization import Deserializer, Serialized
    from bokeh.document import Document

    started = time.perf_counter()
    (doc_json.content if isinstance(doc_json, Serialized) else doc_json)["defs"] = []
    struct = Deserializer().deserialize(doc_json)  # as Document.from_json
    replacement = Document()
    replacement._config = struct["config"]
    with replacement.models.freeze():
        for root in struct["roots"]:
            replacement.add_root(root)
    replacement.title = struct["title"]
    with self.models.freeze():
        replacement._destructively_move(self)
    CLIENT_BUILD_S.append(time.perf_counter() - started)


#: How long each page received took this client to build [s] (:func:`join` reads it).
CLIENT_BUILD_S: list[float] = []


def _client_loop():
    from tornado.ioloop import IOLoop

    asyncio.set_event_loop(asyncio.new_event_loop())
    return IOLoop.current()


#: Set (``--client-nagle``), the protocol clients leave Nagle's algorithm on, as Tornado's
#: client does by default: a Bokeh message is several frames, and each update's frames after
#: the first waited ~40 ms for the server's delayed acknowledgement (one client alone, idle:
#: κ → headline 71-78 ms with it, 34 ms without). A browser sends each frame at once (Chromium
#: sets ``TCP_NODELAY`` on its sockets; the server saw a page's three frames within 0.2 ms),
#: so by default the crowd does too; before 2026-12-25 every crowd figure included the delay.
CLIENT_NAGLE_ENV = "VIBRING_ROOM_CLIENT_NAGLE"


def join(url: str, arguments: dict | None = None):
    """A new session over the protocol, as ``bokeh.client.pull_session`` makes it (of the
    link whose query is ``arguments``, if given), timed in its parts: ``(session, seconds it
    took, loop, parts)``, where ``parts`` are
    ``connect_s`` (the websocket opened and acknowledged: the server has made the session
    and its page), ``send_s`` (the page asked for until it has arrived: the server
    serialising it, and the transfer) and ``client_build_s`` (this client building it)."""
    from bokeh.client.session import ClientSession
    from bokeh.client.util import websocket_url_for_server_url
    from bokeh.events import DocumentReady

    loop = _client_loop()
    start = time.perf_counter()
    session = ClientSession(websocket_url=websocket_url_for_server_url(url), io_loop=loop,
                            arguments=arguments)
    session.connect()
    if not os.environ.get(CLIENT_NAGLE_ENV):  # as a browser's socket (see CLIENT_NAGLE_ENV)
        session._connection._socket._socket.protocol.set_nodelay(True)
    connected = time.perf_counter()
    CLIENT_BUILD_S.clear()
    session.pull()  # connected already: the page asked for, received and built
    # What BokehJS sends once the page is drawn: Panel runs its on-load work and from then
    # on batches each update into one message, as for a browser.
    session.document.callbacks.send_event(DocumentReady())
    # And, once it has painted, that it has (the explorer then sends what follows the first
    # paint, as to a browser; pages of earlier revisions have no such report).
    for model in session.document.models:
        if "painted" in model.properties() and "width" in model.properties():
            model.painted = True
    seconds = time.perf_counter() - start
    build = sum(CLIENT_BUILD_S)
    parts = {"connect_s": connected - start, "client_build_s": build,
             "send_s": seconds - (connected - start) - build}
    return session, seconds, loop, parts


def _kappa_slider(doc):
    """The κ slider's model: the slider's own (``app.ui.slider``), or the noUiSlider of
    Panel's editable slider in pages of earlier revisions."""
    return next(m for m in doc.models
                if (type(m).__name__ == "Slider" and m.start == 0.05 and m.end == 0.99)
                or (str(getattr(m, "label", "")).startswith("κ,") and "step" in m.properties()))


def _headline(doc):
    return next(m for m in doc.models if type(m).__name__ == "HTML"
                and "peak-ft" in str(getattr(m, "text", "")))


class CrowdUser(threading.Thread):
    """Moves κ every :data:`MOVE_PERIOD_S` and waits for the new headline; what it sees goes
    on ``report`` as ``("joined", seconds)``, ``("update", time answered, seconds)`` and
    ``("stalled",)``."""

    def __init__(self, url: str, index: int, stop, report):
        super().__init__(daemon=True)
        self.url, self.index, self.stop_event, self.report = url, index, stop, report

    def run(self):
        session, seconds, loop, _ = join(self.url)
        self.report.put(("joined", seconds))
        doc = session.document
        slider, head = _kappa_slider(doc), _headline(doc)
        state = {"sent": None, "n": 0}
        values = (0.60 + 0.01 * self.index, 0.61 + 0.01 * self.index)

        def answered(attr, old, new):
            if state["sent"] is not None:
                now = time.perf_counter()
                self.report.put(("update", time.monotonic(), now - state["sent"]))
                state["sent"] = None

        head.on_change("text", answered)

        def move():
            if self.stop_event.is_set():
                session.close()
                return
            now = time.perf_counter()
            if state["sent"] is not None:
                if now - state["sent"] < STALL_S:  # still waiting for the last one
                    loop.call_later(0.02, move)
                    return
                self.report.put(("stalled",))
                state["sent"] = None
            state["n"] += 1
            state["sent"] = now
            slider.value = values[state["n"] % 2]
            loop.call_later(MOVE_PERIOD_S, move)

        loop.call_later(0.1, move)
        session._connection.loop_until_closed()  # bokeh.client's own message loop


class Joiner(threading.Thread):
    """Joins, stays :data:`STAY_S`, leaves; again every :data:`JOIN_PERIOD_S`. Reports
    ``("joined_periodic", seconds)`` on ``report``."""

    def __init__(self, url: str, stop, report):
        super().__init__(daemon=True)
        self.url, self.stop_event, self.report = url, stop, report

    def run(self):
        while not self.stop_event.is_set():
            started = time.perf_counter()
            session, seconds, loop, parts = join(self.url)
            self.report.put(("joined_periodic", seconds, parts))
            loop.call_later(STAY_S, session.close)
            session._connection.loop_until_closed()
            rest = JOIN_PERIOD_S - (time.perf_counter() - started)
            if rest > 0:
                self.stop_event.wait(rest)


def _user_process(kind: str, url: str, index: int, stop, report) -> None:
    """One simulated user in a process of its own, as each real user has a machine of their
    own (in one process the users' clients share one interpreter lock, and the harness's
    own queueing would be measured as the server's)."""
    threading.stack_size(CLIENT_STACK_BYTES)  # the client thread's (see above)
    from bokeh.document import Document

    Document.replace_with_json = _replace_with_json_walking_once
    user = CrowdUser(url, index, stop, report) if kind == "crowd" else Joiner(url, stop, report)
    user.start()
    user.join()
    report.put(("done", kind))


def start_users(url: str, crowd: int, stop, report, joiner: bool = False) -> list:
    """``crowd`` crowd users (or the one joiner), each its own process."""
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")  # not fork: this process runs browser threads
    kinds = ["joiner"] if joiner else ["crowd"] * crowd
    procs = [ctx.Process(target=_user_process, args=(kind, url, i, stop, report), daemon=True)
             for i, kind in enumerate(kinds)]
    for proc in procs:
        proc.start()
    return procs


#: A key press the page has not answered within this is counted as unanswered [s] (not as a
#: latency: the statistics are of the answered ones).
PRESS_TIMEOUT_S = 15.0


def page_stats(seconds: list[float]) -> dict:
    """:func:`stats` of the answered presses, with ``unanswered``: those past the timeout."""
    answered = [s for s in seconds if s < PRESS_TIMEOUT_S]
    return {**stats(answered), "unanswered": len(seconds) - len(answered)}


#: What the page showed when a press went unanswered (:data:`PRESS_STATE_JS`), one entry per
#: such press: the run reports them, so that a lost answer can be told from a lost press.
UNANSWERED: list[dict] = []

PRESS_STATE_JS = """
() => {
  const doc = Bokeh.documents[0];
  const models = [...doc.all_models];
  const heads = models.filter(m => typeof m.text === "string" && m.text.includes("peak-ft"));
  const kappa = models.find(m => (m.type === "Slider" && m.start === 0.05 && m.end === 0.99)
    || (typeof m.label === "string" && m.label.startsWith("κ,") && m.step !== undefined));
  const active = document.activeElement;
  return {headlines: heads.length, kappa: kappa ? kappa.value : null,
          peak_ft: heads.length ? heads[0].text.replace(/<[^>]*>/g, " ").slice(0, 120) : null,
          focused: active ? (active.getAttribute("aria-label") || active.tagName) : null};
}
"""


_PRESSES = itertools.count()


def measure_page(page, presses: int) -> list[float]:
    from app.ui.controls import label
    from vibring_core import Design

    handle = page.get_by_role("slider", name=label(Design.param["kappa"]), exact=True)
    handle.focus()
    out = []
    for _ in range(presses):
        page.evaluate(KEY_JS)
        before = page.evaluate(PRESS_STATE_JS)
        # Right, left, right, ... across calls too: κ stays at 0.70-0.71 (an odd number of
        # presses a call walked it up a step each call, to the slider's end, where a press
        # changes nothing and goes unanswered).
        page.keyboard.press("ArrowRight" if next(_PRESSES) % 2 == 0 else "ArrowLeft")
        out.append(page.evaluate(
            "() => Promise.race([window.__done, new Promise(r => setTimeout(() => r(1e9), "
            f"{1e3 * PRESS_TIMEOUT_S:.0f}))])") / 1e3)
        if out[-1] >= PRESS_TIMEOUT_S:
            UNANSWERED.append({"at_epoch_s": time.time(), "before": before,
                               "after": page.evaluate(PRESS_STATE_JS)})
            handle.focus()
        page.wait_for_timeout(150)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--crowd", type=int, default=7)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--presses", type=int, default=30)
    parser.add_argument("--after", type=float, default=45.0)
    parser.add_argument("--serve-args", default="", help="extra `vibring serve` options")
    parser.add_argument("--balanced", action="store_true",
                        help="two `vibring serve` processes behind nginx with the shipped "
                        "recipe (docs/deploy/nginx.conf): one per core")
    parser.add_argument("--only-balanced", action="store_true",
                        help="only the two processes behind nginx (not one process before)")
    parser.add_argument("--compare", metavar="REV",
                        help="the same measurements of git revision REV (a worktree), after")
    parser.add_argument("--compare-first", action="store_true",
                        help="measure --compare's revision before this checkout (the one "
                             "measured first has done better here: run both orders)")
    parser.add_argument("--client-nagle", action="store_true",
                        help="the protocol clients keep Nagle's algorithm on, as the crowd did "
                             "before 2026-12-25 (see CLIENT_NAGLE_ENV)")
    parser.add_argument("--output", default=str(ROOT / "benchmarks" / "room.json"))
    args = parser.parse_args(argv)
    if args.client_nagle:  # the users' processes are spawned: they read it from the environment
        os.environ[CLIENT_NAGLE_ENV] = "1"

    serve_args = ("--max-builds-per-client", "1000", *args.serve_args.split())
    checkouts = {"": (ROOT, None)}
    with contextlib.ExitStack() as stack:
        if args.compare:
            tree = worktree(stack, args.compare)
            checkouts[f" at {args.compare}"] = (tree, {**os.environ, "PYTHONPATH": str(tree)})
            if args.compare_first:
                checkouts = dict(reversed(list(checkouts.items())))
        results = {}
        for suffix, (cwd, env) in checkouts.items():
            if not args.only_balanced:
                results["one_process" + suffix] = measure(args, serve_args, False, cwd, env)
            if args.balanced or args.only_balanced:
                results["two_processes_nginx" + suffix] = measure(args, serve_args, True,
                                                                  cwd, env)
    Path(args.output).write_text(json.dumps(results, indent=2) + "\n")
    for name, result in results.items():
        print(f"\n{name}")
        report(args, result)
    print(f"wrote {args.output}")
    return 0


def measure(args, serve_args: tuple, balanced: bool, cwd: Path = ROOT,
            env: dict | None = None) -> dict:
    """One measurement: one server, or two behind nginx (the shipped recipe), of the
    checkout at ``cwd``."""
    with contextlib.ExitStack() as stack:
        if balanced:
            from app.serve.deploy import balanced_explorer

            running = stack.enter_context(balanced_explorer(serve_args, cwd=cwd, env=env))
            url, pids = running.url + "/", [p.pid for p in running.backends]
            logs = running.backend_logs
        else:
            url, pid, log = serve_process(stack, serve_args, cwd=cwd, env=env)
            pids, logs = [pid], [log]
        result = run(args, url, pids)
        text = "".join(log.read_text() for log in logs)
    result["processes"] = len(pids)
    result["sessions_logged_opened"] = text.count("session opened")
    result["sessions_logged_closed"] = text.count("session closed")
    result["collections"] = collections_logged(text, result["load_window_epoch_s"])
    result["server_warnings"] = warnings_logged(text)
    return result


STAMPED = re.compile(r"^\d{4}-\d\d-\d\d \d\d:\d\d:\d\d")


def warnings_logged(text: str, most: int = 200) -> list[str]:
    """The servers' warnings and errors, each with the traceback logged under it."""
    out, inside = [], False
    for line in text.splitlines():
        if STAMPED.match(line):
            inside = "WARNING" in line or "ERROR" in line
        elif "WARNING" in line or "ERROR" in line:
            inside = True
        if inside:
            out.append(line)
    return out[:most]


COLLECTED = re.compile(r"^(\S+ \S+) vibring\.sessions INFO closed sessions collected ?"
                       r"(?:\((.*)\))?: (\d+) objects freed in (\d+) ms", re.MULTILINE)


def collections_logged(text: str, window: list[float]) -> list[dict]:
    """The servers' collections of closed sessions (``app.serve.memory``) from their logs: when
    (relative to the loaded window's start [s]), why, objects freed, the pause [ms], and
    whether it fell inside the loaded window."""
    from datetime import datetime

    found = []
    for stamp, reason, freed, ms in COLLECTED.findall(text):
        at = datetime.strptime(stamp, "%Y-%m-%d %H:%M:%S,%f").timestamp()
        found.append({"at_s": round(at - window[0], 1), "reason": reason or "after a close",
                      "freed": int(freed),
                      "pause_ms": int(ms), "under_load": window[0] <= at <= window[1]})
    return found


def serve_process(stack: contextlib.ExitStack, serve_args=(), cwd: Path = ROOT,
                  env: dict | None = None) -> tuple[str, int, Path]:
    """``vibring serve`` with ``serve_args`` from the checkout at ``cwd``, stopped when
    ``stack`` closes: its URL, PID and log file."""
    from app.headless import free_port

    port = free_port()
    log = Path(stack.enter_context(tempfile.TemporaryDirectory())) / "server.log"
    out = stack.enter_context(log.open("w"))
    server = subprocess.Popen([sys.executable, "-m", "app", "serve", "--port", str(port),
                               *serve_args], cwd=cwd, env=env, stdout=out,
                              stderr=subprocess.STDOUT)
    stack.callback(_stop, server)
    return f"http://127.0.0.1:{port}/", server.pid, log


def servers_side_by_side(stack: contextlib.ExitStack, revs, env: dict | None = None,
                         max_builds: int = 100_000) -> dict[str, tuple[str, Path | None]]:
    """``vibring serve`` from this checkout and from each git revision of ``revs`` (a
    temporary worktree each), live, stopped when ``stack`` closes: name (``this checkout``
    or the revision) → (base URL, this checkout's log file or ``None``). ``env`` is added to
    each server's environment."""
    from app.headless import wait_until_live

    trees = {"this checkout": ROOT}
    for rev in revs:
        trees[rev] = worktree(stack, rev)
    out = {}
    for name, cwd in trees.items():
        url, _, log = serve_process(stack, ("--max-builds-per-client", str(max_builds)),
                                    cwd=cwd, env={**os.environ, "PYTHONPATH": str(cwd),
                                                  **(env or {})})
        wait_until_live(url + "liveness", timeout=60)
        out[name] = (url, log if cwd == ROOT else None)
    return out


def browser_for(stack: contextlib.ExitStack):
    """Headless Chromium (:func:`app.headless.launch`), closed when ``stack`` closes."""
    from playwright.sync_api import sync_playwright

    from app.headless import launch

    browser = launch(stack.enter_context(sync_playwright()))
    stack.callback(browser.close)
    return browser


def pages_side_by_side(revs, pages: int, page_run) -> dict[str, dict]:
    """``page_run(browser, url) -> dict`` on ``pages`` fresh pages of each server of
    :func:`servers_side_by_side` (this checkout, then each of ``revs``), interleaved so that
    the machine's drift falls on all alike; name → the p50 of each of its keys."""
    import statistics

    with contextlib.ExitStack() as stack:
        urls = {name: url for name, (url, _) in servers_side_by_side(stack, revs).items()}
        browser = browser_for(stack)
        runs = {name: [] for name in urls}
        for _ in range(pages):
            for name, url in urls.items():
                runs[name].append(page_run(browser, url))
    return {name: {k: statistics.median(r[k] for r in rs) for k in rs[0]}
            for name, rs in runs.items()}


def worktree(stack: contextlib.ExitStack, rev: str) -> Path:
    path = Path(stack.enter_context(tempfile.TemporaryDirectory())) / "tree"
    subprocess.run(["git", "worktree", "add", "--detach", "-q", str(path), rev], cwd=ROOT,
                   check=True)
    stack.callback(subprocess.run, ["git", "worktree", "remove", "--force", str(path)],
                   cwd=ROOT, check=False)
    return path


def _stop(server) -> None:
    server.terminate()
    try:
        server.wait(timeout=10)
    except subprocess.TimeoutExpired:
        server.kill()
        server.wait()


def run(args, url: str, pids: list[int]) -> dict:
    """The measurement against the explorer at ``url`` (served by the processes ``pids``)."""
    from playwright.sync_api import sync_playwright

    from app.headless import launch, wait_for_render, wait_until_live

    rss = lambda: sum(rss_mb(pid) for pid in pids)  # noqa: E731
    result: dict = {"crowd": args.crowd, "seconds": args.seconds,
                    "client_nagle": bool(os.environ.get(CLIENT_NAGLE_ENV))}
    wait_until_live(url + "liveness")
    with sync_playwright() as pw:
        browser = launch(pw)
        ctx = browser.new_context(viewport={"width": 1600, "height": 1000})
        page = ctx.new_page()
        start = time.perf_counter()
        page.goto(url)
        wait_for_render(page, whole_page=False)
        result["page_load_alone_s"] = time.perf_counter() - start
        time.sleep(2.0)
        result["rss_before_mb"] = rss()
        result["page_alone"] = page_stats(measure_page(page, args.presses))

        import multiprocessing

        mp = multiprocessing.get_context("spawn")
        stop, report = mp.Event(), mp.Queue()
        out = {"joins": [], "joins_periodic": [], "join_parts": [], "updates": [], "stalled": 0, "done": 0}

        def drain(until=None):
            """Take what the users have reported (waiting up to 0.2 s for more while
            ``until()`` does not hold yet)."""
            import queue

            deadline = time.monotonic() + 0.2
            while True:
                try:
                    wait = deadline - time.monotonic() if until is not None else 0
                    item = report.get(timeout=max(wait, 0)) if wait > 0 else report.get_nowait()
                except queue.Empty:
                    return
                kind = item[0]
                if kind == "joined":
                    out["joins"].append(item[1])
                elif kind == "joined_periodic":
                    out["joins_periodic"].append(item[1])
                    out["join_parts"].append(item[2])
                elif kind == "update":
                    out["updates"].append(item[1:])
                elif kind == "stalled":
                    out["stalled"] += 1
                else:
                    out["done"] += 1
                if until is not None and until():
                    return

        crowd = start_users(url, args.crowd, stop, report)
        deadline = time.monotonic() + 180
        while len(out["joins"]) < args.crowd and time.monotonic() < deadline:
            drain(lambda: len(out["joins"]) >= args.crowd)
        joiner = start_users(url, 0, stop, report, joiner=True)
        users = crowd + joiner
        loaded = []
        # CPU of the servers and of the harness (the users' processes, this one's page
        # driver) over the loaded window: what one update costs a server, and what the
        # harness itself takes of the machine's two cores.
        harness = lambda: cpu_s(os.getpid()) + sum(cpu_s(u.pid) for u in users)  # noqa: E731
        cpu_before = [cpu_s(pid) for pid in pids] + [harness()]
        t_start = time.monotonic()
        epoch_start = time.time()
        t_end = t_start + args.seconds
        while time.monotonic() < t_end:
            loaded += measure_page(page, 5)
            drain()
        t_stop = time.monotonic()
        # the window as it ran (its last page measurement ends past args.seconds)
        result["load_window_epoch_s"] = [epoch_start, time.time()]
        window = t_stop - t_start
        cpu_used = [cpu_s(pid) for pid in pids] + [harness()]
        result["rss_with_everyone_mb"] = rss()
        stop.set()
        deadline = time.monotonic() + 20
        while out["done"] < len(users) and time.monotonic() < deadline:
            drain(lambda: out["done"] >= len(users))
        for user in users:
            user.join(timeout=5)
            if user.is_alive():
                user.kill()
        in_window = [seconds for at, seconds in out["updates"] if t_start <= at <= t_stop]
        served = len(in_window) + len(loaded)
        servers_cpu = sum(b - a for a, b in zip(cpu_before[:-1], cpu_used[:-1]))
        result["window_s"] = window
        result["servers_cpu_share"] = servers_cpu / window  # cores busy
        result["harness_cpu_share"] = (cpu_used[-1] - cpu_before[-1]) / window
        result["updates_answered"] = served
        result["server_cpu_ms_per_update"] = servers_cpu / max(served, 1) * 1e3
        result["page_under_load"] = page_stats(loaded)
        result["unanswered_presses"] = list(UNANSWERED)
        UNANSWERED.clear()
        result["crowd_updates"] = stats([seconds for _, seconds in out["updates"]])
        # The same, only those answered in the loaded window (everyone joined, the joiner
        # coming and going): without the crowd's own arrival and its leaving.
        result["crowd_updates_in_window"] = stats(
            [seconds for at, seconds in out["updates"] if t_start <= at <= t_stop])
        result["crowd_stalled_over_2s"] = out["stalled"]
        result["crowd_joins"] = stats(out["joins"])
        result["periodic_joins"] = stats(out["joins_periodic"])
        result["periodic_join_parts"] = {
            part: stats([parts[part] for parts in out["join_parts"]])
            for part in ("connect_s", "send_s", "client_build_s")}
        ctx.close()
        browser.close()
    time.sleep(args.after)
    result["rss_after_mb"] = rss()
    result["after_s"] = args.after
    return result


def report(args, result: dict) -> None:
    a, b = result["page_alone"], result["page_under_load"]
    c, j, pj = result["crowd_updates"], result["crowd_joins"], result["periodic_joins"]
    print(f"{'':44} {'alone':>12} {'under load':>16}")
    print(f"{'browser page κ key → Peak FT, p50 / p95':44} {a['p50_ms']:5.0f} / {a['p95_ms']:4.0f} ms"
          f" {b['p50_ms']:7.0f} / {b['p95_ms']:4.0f} ms, max {b['max_ms']:.0f} ms; "
          f"{a.get('unanswered', 0) + b.get('unanswered', 0)} presses unanswered in "
          f"{PRESS_TIMEOUT_S:.0f} s")
    print(f"{'crowd updates p50 / p95 / max (all)':44} {'':>12} {c['p50_ms']:5.0f} / {c['p95_ms']:4.0f}"
          f" / {c['max_ms']:.0f} ms, {result['crowd_stalled_over_2s']} stalled > 2 s")
    if result.get("crowd_updates_in_window", {}).get("n"):
        w = result["crowd_updates_in_window"]
        print(f"{'  of which in the loaded window':44} {'':>12} {w['p50_ms']:5.0f} / "
              f"{w['p95_ms']:4.0f} / {w['max_ms']:.0f} ms ({w['n']} of {c['n']})")
    print(f"{'joins: crowd median / max':44} {'':>12} {j['p50_ms'] / 1e3:5.1f} / "
          f"{j['max_ms'] / 1e3:.1f} s")
    print(f"{'joins: every 4 s, median / max':44} {result['page_load_alone_s']:9.1f} s "
          f"{pj['p50_ms'] / 1e3:5.1f} / {pj['max_ms'] / 1e3:.1f} s")
    if "periodic_join_parts" in result:
        parts = result["periodic_join_parts"]
        print(f"{'  of which: session made / page sent / built':44} {'':>12} " + " / ".join(
            f"{parts[p]['p50_ms'] / 1e3:.2f}-{parts[p]['max_ms'] / 1e3:.2f}"
            for p in ("connect_s", "send_s", "client_build_s")) + " s (median-max)")
    print(f"{'server CPU under load':44} {result['servers_cpu_share']:.2f} cores, "
          f"{result['server_cpu_ms_per_update']:.0f} ms an update "
          f"({result['updates_answered']} in {result['window_s']:.0f} s); the clients "
          f"{result['harness_cpu_share']:.2f} cores")
    print(f"{'server RSS before → everyone → after':44} {result['rss_before_mb']:.0f} MB → "
          f"{result['rss_with_everyone_mb']:.0f} MB → {result['rss_after_mb']:.0f} MB "
          f"({args.after:.0f} s after)")
    loaded = [c for c in result["collections"] if c["under_load"]]
    print(f"{'collections of closed sessions, under load':44} {len(loaded)}"
          + (f", longest {max(c['pause_ms'] for c in loaded)} ms" if loaded else "")
          + f"; {len(result['collections'])} in all ("
          + ", ".join(f"{c['reason']}: {c['pause_ms']} ms" for c in result["collections"])
          + ")")


if __name__ == "__main__":
    sys.exit(main())
