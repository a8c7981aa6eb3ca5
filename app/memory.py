"""Keep Python's full garbage collections off the slider's update path.

A session holds ~600 Bokeh/Panel models and their Python objects for as long as it is open. A
full (generation 2) collection walks all of them, every session's: 15-85 ms on this machine,
measured with ``gc.callbacks`` during slider steps, and each one that lands during an update
is a visible stall. Once a page is built its objects are moved out of the collector's view
(:func:`gc.freeze`); when a session closes they are handed back and collected once, off the
update path, so closed sessions do not leak.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc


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


def collect_closed_session(session_context) -> None:
    """After a session closes: collect everything once (its objects included), then exempt the
    survivors again, and hand the freed heap back to the system (glibc ``malloc_trim``: the
    allocator otherwise keeps it, and the server's memory would not come back after a room
    has left)."""
    gc.unfreeze()
    gc.collect()
    gc.freeze()
    if _TRIM is not None:
        _TRIM(0)


def install(state, release=None) -> None:
    """Register both with Panel for the current session (``pn.state``); no-op outside one.

    ``release`` is called when the session closes, before the collection: it drops what
    would keep the session's objects alive (see :func:`app.internals.release_links`).
    """
    doc = state.curdoc
    if doc is None or doc.session_context is None:
        return
    state.onload(freeze_built_objects)

    def closed(session_context):
        if release is not None:
            release()
        collect_closed_session(session_context)

    state.on_session_destroyed(closed)
