"""Keep Python's full garbage collections off the slider's update path.

A session holds ~600 Bokeh/Panel models and their Python objects for as long as it is open. A
full (generation 2) collection walks all of them, every session's: 15-85 ms on this machine,
measured with ``gc.callbacks`` during slider steps, and each one that lands during an update
is a visible stall. Once a page is built its objects are moved out of the collector's view
(:func:`gc.freeze`); when sessions close they are handed back and collected once, a few seconds
later and off the update path (a room leaving is one collection), so closed sessions do not
leak.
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


#: A closing session's collection waits this long for others to close [s] (a room leaving
#: is one collection, not one per tab), and never longer than the second figure after the
#: first close it serves. Nothing else runs during a collection: freeing a closed session's
#: ~56 000 objects takes ~60 ms on this machine (and walking the open ones a few ms each), so
#: the pauses are kept short (a few sessions each) rather than rare and long.
COLLECT_DELAY_S = 3.0
COLLECT_MAX_WAIT_S = 20.0
_collect = {"handle": None, "loop": None, "first": None, "runs": 0}


def collect_now() -> None:
    """Collect everything once (the closed sessions' objects included), exempt the survivors
    again, and hand the freed heap back to the system (glibc ``malloc_trim``: the allocator
    otherwise keeps it, and the server's memory would not come back after a room has left;
    jemalloc, which ``vibring serve`` prefers, purges by itself on its own thread)."""
    _collect["handle"] = _collect["loop"] = _collect["first"] = None
    _collect["runs"] += 1
    start = time.perf_counter()
    gc.unfreeze()
    freed = gc.collect()
    gc.freeze()
    collected = time.perf_counter()
    if _TRIM is not None:
        _TRIM(0)
    log.info("closed sessions collected: %d objects freed in %.0f ms, heap trimmed in %.0f ms",
             freed, 1e3 * (collected - start), 1e3 * (time.perf_counter() - collected))


def collect_closed_session(session_context) -> None:
    """After a session closes: one full collection, deferred on the server's loop so that a
    burst of closes costs one pause (~20 ms a live session on this machine) instead of one
    each, and never run inside another session's update. Without a running loop: at once."""
    import asyncio

    from tornado.ioloop import IOLoop

    try:
        asyncio.get_running_loop()
    except RuntimeError:  # no loop running here (a script, a test): at once
        collect_now()
        return
    loop = IOLoop.current()
    now = loop.time()
    if _collect["loop"] is not loop:  # the first close (or another server's loop)
        _collect.update(handle=None, loop=loop, first=now)
    if _collect["handle"] is not None:
        loop.remove_timeout(_collect["handle"])
    delay = max(0.0, min(COLLECT_DELAY_S, _collect["first"] + COLLECT_MAX_WAIT_S - now))
    _collect["handle"] = loop.call_later(delay, collect_now)


def install(state, release=None) -> None:
    """Register both with Panel for the current session (``pn.state``); no-op outside one.

    ``release`` is called when the session closes, before the collection: it drops what
    would keep the session's objects alive (see :func:`app.internals.release_links`).
    """
    from app import sessions

    doc = state.curdoc
    if doc is None or doc.session_context is None:
        return
    state.onload(freeze_built_objects)
    sessions.opened()
    sessions.expire_when_left(doc)

    def closed(session_context):
        sessions.closed(session_context.id)
        if release is not None:
            release()
        collect_closed_session(session_context)

    state.on_session_destroyed(closed)
