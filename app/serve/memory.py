"""Keep Python's full garbage collections off the slider's update path, and short.

A session holds ~500 Bokeh/Panel models and ~36 000 Python objects for as long as it is
open; what a server process imported (Panel, Bokeh, numpy, the model: ~160 000 objects) for
as long as it runs. A full (generation 2) collection walks every object not frozen
(:func:`gc.freeze`), and every update waits for it. A ``vibring serve`` process freezes
its own objects once, as it starts, and takes the full collections over
(:func:`own_full_collections`: Python's automatic ones off, its young generations collected
as before): no collection walks the server's own objects again. Closed sessions are
collected once, later and off the update path: at once when no session is left open, else
in a lull, else after four closes or a minute; with sessions open and none closing, what
reached the old generation is collected in a lull a minute after the last collection, or
after four (:func:`why_collect`). Closed sessions do not leak, and a busy room is not paused
at every tab that leaves.

Before, each built page was frozen and everything unfrozen to collect, so each collection
walked the server's own objects too: six pages open, 166 → 70 ms a collection here, idle;
four of them closed and freed, 207 → 100 ms (docs/performance.md).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import logging
import time

log = logging.getLogger("vibring.sessions")


#: Python's threshold for its automatic full collections, once the server runs them itself
#: (a count of young collections no server reaches: ~7 000 allocations each).
AUTOMATIC_FULL_OFF = 2**30


def own_full_collections() -> None:
    """Freeze every object alive now (the server's imports: no collection walks them again)
    and turn Python's automatic full collections off, the young generations collected as
    before; the server's checks run the full ones (:func:`why_collect`). Once, as a server
    process starts (``vibring serve``, before ``--num-procs`` forks: the workers share the
    frozen objects' pages); not in the tests' in-process servers, whose process holds every
    test's objects."""
    gc.collect()
    gc.freeze()
    young, middle, _ = gc.get_threshold()
    gc.set_threshold(young, middle, AUTOMATIC_FULL_OFF)
    _collect["owned"] = True
    _collect["last_full"] = time.monotonic()
    log.info("full collections are the server's own: %d objects frozen at its start",
             gc.get_freeze_count())


def _malloc_trim():
    """glibc's ``malloc_trim``, or ``None`` (another C library)."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        return libc.malloc_trim
    except (OSError, AttributeError):
        return None


_TRIM = _malloc_trim()


#: A collection's pause is a walk of every *open* session's objects (~25 ms an open session
#: here, idle) plus freeing the closed ones' (~55 ms each), and everyone's updates wait for
#: it. Collecting at every close (a busy room: every few seconds) paid the walk each time,
#: ~15 % of a loaded server's time. So closed sessions are collected in batches and, where
#: possible, when nobody is working: the server checks every :data:`CHECK_PERIOD_S` and
#: collects once no session is open, or the process has used less than :data:`IDLE_CORES` of
#: a core since the last check (a lull), or, under steady load, once :data:`MAX_PENDING`
#: sessions have closed or the first of them closed :data:`MAX_WAIT_S` ago (memory held
#: meanwhile: ~5 MB a closed session). The batch is kept small: freeing is part of the pause
#: (~100 ms a closed session on a loaded machine, the walk ~450 ms there): six closed made a
#: 0.9-1.5 s pause in the room benchmark, four make it ~1 s at most, at ~60 % less pause a
#: close than one collection each.
CHECK_PERIOD_S = 0.5
IDLE_CORES = 0.1
MAX_PENDING = 4
MAX_WAIT_S = 60.0
#: With sessions open and none closing (the server's full collections its own): what reached
#: the old generation is collected in a lull once this long has passed since the last
#: collection, or at four times this whatever the load [s]. A collection of the old
#: generation walks the open sessions' objects (~12 ms each here, idle); what it frees is
#: what the updates left there (~100 objects in 300 updates here).
FULL_EVERY_S = 60.0
_collect = {"handle": None, "loop": None, "first": None, "pending": 0, "runs": 0,
            "cpu": None, "owned": False, "last_full": None}


def collect_now(reason: str = "now") -> None:
    """Collect everything once (the closed sessions' objects included), exempt the survivors
    again, and hand the freed heap back to the system (glibc ``malloc_trim``: the allocator
    otherwise keeps it, and the server's memory would not come back after a room has left;
    jemalloc, which ``vibring serve`` prefers, purges by itself on its own thread)."""
    # A check still scheduled finds no loop and stops (it is not cancelled from here: this
    # may be another thread than the loop's).
    _collect.update(handle=None, loop=None, first=None, pending=0, cpu=None)
    _collect["runs"] += 1
    start = time.perf_counter()
    freed = gc.collect()  # (the objects frozen at the start stay so: never walked again)
    collected = time.perf_counter()
    _collect["last_full"] = time.monotonic()
    if _TRIM is not None:
        _TRIM(0)
    log.info("closed sessions collected (%s): %d objects freed in %.0f ms, heap trimmed in "
             "%.0f ms", reason, freed, 1e3 * (collected - start),
             1e3 * (time.perf_counter() - collected))


def why_collect(open_sessions: int, cores_used: float | None, pending: int,
                waited_s: float, since_full_s: float | None = None) -> str | None:
    """Whether to collect now, and why (``None``: not yet).

    Parameters
    ----------
    open_sessions : int
        Sessions still open in this process.
    cores_used : float or None
        The process's CPU use since the last check [cores]; ``None`` before a first check.
    pending : int
        Sessions closed since the last collection.
    waited_s : float
        Time since the first of them closed [s].
    since_full_s : float, optional
        Time since the last full collection [s], where the server runs them itself
        (:func:`own_full_collections`); ``None``: Python does.
    """
    if pending <= 0:
        if since_full_s is None:
            return None
        if (since_full_s >= FULL_EVERY_S and cores_used is not None
                and cores_used < IDLE_CORES):
            return "the old generation, in a lull"
        if since_full_s >= 4 * FULL_EVERY_S:
            return f"the old generation, {since_full_s:.0f} s since the last"
        return None
    if open_sessions <= 0:
        return "no session open"
    if cores_used is not None and cores_used < IDLE_CORES:
        return "a lull"
    if pending >= MAX_PENDING:
        return f"{pending} closed sessions waiting"
    if waited_s >= MAX_WAIT_S:
        return f"waited {waited_s:.0f} s"
    return None


def _check(handle_of) -> None:
    """The server loop's periodic look at whether to collect (see :func:`why_collect`);
    ``handle_of`` is the one-item list of this check's own timeout, so that a check left over
    from before a collection stops instead of running beside the new one."""
    from app.serve import sessions

    loop = _collect["loop"]
    if loop is None or _collect["handle"] is not handle_of[0]:
        return
    _collect["handle"] = None
    now, cpu = loop.time(), time.process_time()
    last = _collect["cpu"]
    cores = None if last is None else (cpu - last[1]) / max(now - last[0], 1e-6)
    _collect["cpu"] = (now, cpu)
    open_sessions = sessions.open_sessions()
    since_full = time.monotonic() - _collect["last_full"] if _collect["owned"] else None
    waited = now - _collect["first"] if _collect["first"] is not None else 0.0
    reason = why_collect(open_sessions, cores, _collect["pending"], waited, since_full)
    if reason is not None:
        collect_now(reason)
    # Closed sessions still waiting, or (the server's full collections its own) the old
    # generation's checks while sessions are open: the next check.
    if _collect["pending"] > 0 or (_collect["owned"] and open_sessions > 0):
        watch(loop)


def _schedule_check(loop) -> None:
    handle_of: list = []
    handle_of.append(loop.call_later(CHECK_PERIOD_S, _check, handle_of))
    _collect["handle"] = handle_of[0]


def _running_loop():
    """The server's loop running here (Tornado's), or ``None`` (a script, a test)."""
    import asyncio

    from tornado.ioloop import IOLoop

    try:
        asyncio.get_running_loop()
    except RuntimeError:
        return None
    return IOLoop.current()


def watch(loop) -> None:
    """Have the server's periodic check (:func:`_check`) running on ``loop``."""
    if _collect["loop"] is not loop:  # the first since a collection (or another loop)
        _collect.update(handle=None, loop=loop, first=None, pending=0, cpu=None)
    if _collect["handle"] is None:
        _collect["cpu"] = (loop.time(), time.process_time())
        _schedule_check(loop)


def collect_closed_session(session_context) -> None:
    """After a session closes: its objects are collected later, on the server's loop and never
    inside another session's update, when :func:`why_collect` says (a room leaving is one
    pause, not one per tab). Without a running loop (a script, a test): at once."""
    loop = _running_loop()
    if loop is None:  # no loop running here (a script, a test): at once
        collect_now()
        return
    watch(loop)
    if _collect["pending"] == 0:
        _collect["first"] = loop.time()
    _collect["pending"] += 1


def install(state, release=None) -> None:
    """Count the current session (``pn.state``) and collect it once it has closed; no-op
    outside one.

    ``release`` is called when the session closes, before the collection: it drops what
    would keep the session's objects alive (the page has nothing of the kind today: Panel's
    jslinks would, and it makes none).
    """
    from app.serve import sessions

    doc = state.curdoc
    if doc is None or doc.session_context is None:
        return
    sessions.opened(doc.session_context.id, sessions.session_loop(doc.session_context))
    if _collect["owned"]:  # what reaches the old generation is collected by the checks
        loop = _running_loop()
        if loop is not None:
            watch(loop)
    sessions.expire_when_left(doc)

    def closed(session_context):
        sessions.closed(session_context.id)
        if release is not None:
            release()
        collect_closed_session(session_context)

    state.on_session_destroyed(closed)
