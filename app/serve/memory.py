"""Keep Python's full garbage collections off the slider's update path.

A session holds ~500 Bokeh/Panel models and ~53 000 Python objects for as long as it is open.
A full (generation 2) collection walks all of them, every session's: ~80 ms with one page
built and ~300 ms with a dozen on this machine, idle (``benchmarks/room.py`` logs each), and
every update waits for it. Once a page is built its objects are moved out of the collector's
view (:func:`gc.freeze`); when sessions close they are handed back and collected once, later
and off the update path: at once when no session is left open, else in a lull, else after
four closes or a minute (:func:`why_collect`). Closed sessions do not leak, and a busy
room is not paused at every tab that leaves.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import logging
import time

log = logging.getLogger("vibring.sessions")


def freeze_built_objects() -> None:
    """Exempt every object alive now (the page just built) from automatic collection."""
    gc.freeze()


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
_collect = {"handle": None, "loop": None, "first": None, "pending": 0, "runs": 0,
            "cpu": None}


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
    gc.unfreeze()
    freed = gc.collect()
    gc.freeze()
    collected = time.perf_counter()
    if _TRIM is not None:
        _TRIM(0)
    log.info("closed sessions collected (%s): %d objects freed in %.0f ms, heap trimmed in "
             "%.0f ms", reason, freed, 1e3 * (collected - start),
             1e3 * (time.perf_counter() - collected))


def why_collect(open_sessions: int, cores_used: float | None, pending: int,
                waited_s: float) -> str | None:
    """Whether closed sessions are collected now, and why (``None``: not yet).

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
    """
    if pending <= 0:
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
    reason = why_collect(sessions.open_sessions(), cores, _collect["pending"],
                         now - _collect["first"])
    if reason is not None:
        collect_now(reason)
    else:
        _schedule_check(loop)


def _schedule_check(loop) -> None:
    handle_of: list = []
    handle_of.append(loop.call_later(CHECK_PERIOD_S, _check, handle_of))
    _collect["handle"] = handle_of[0]


def collect_closed_session(session_context) -> None:
    """After a session closes: its objects are collected later, on the server's loop and never
    inside another session's update, when :func:`why_collect` says (a room leaving is one
    pause, not one per tab). Without a running loop (a script, a test): at once."""
    import asyncio

    from tornado.ioloop import IOLoop

    try:
        asyncio.get_running_loop()
    except RuntimeError:  # no loop running here (a script, a test): at once
        collect_now()
        return
    loop = IOLoop.current()
    if _collect["loop"] is not loop:  # the first close since a collection (or another loop)
        _collect.update(handle=None, loop=loop, first=loop.time(), pending=0, cpu=None)
    _collect["pending"] += 1
    if _collect["handle"] is None:
        _collect["cpu"] = (loop.time(), time.process_time())
        _schedule_check(loop)


def install(state, release=None) -> None:
    """Register both with Panel for the current session (``pn.state``); no-op outside one.

    ``release`` is called when the session closes, before the collection: it drops what
    would keep the session's objects alive (the page has nothing of the kind today: Panel's
    jslinks would, and it makes none).
    """
    from app.serve import sessions

    doc = state.curdoc
    if doc is None or doc.session_context is None:
        return
    state.onload(freeze_built_objects)
    sessions.opened(doc.session_context.id, sessions.session_loop(doc.session_context))
    sessions.expire_when_left(doc)

    def closed(session_context):
        sessions.closed(session_context.id)
        if release is not None:
            release()
        collect_closed_session(session_context)

    state.on_session_destroyed(closed)
