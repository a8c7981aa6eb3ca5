"""A page built ahead: the next visitor's explorer, ready before they arrive.

A page view costs the server ~1 s of building (the explorer's ~350 components and its
figures), and in a busy room that build shares the interpreter with everyone's updates: a
join took ~4 s. The server keeps one explorer with the default design built ahead, on its
build thread; a visitor whose link carries no design or map settings takes it (only the
attaching to their session is left, ~0.5 s), and the next one is built after them. A link
with a design builds its own: its first step is that design.

Enabled by :func:`app.server.make_server` (``vibring serve``); without it (``panel serve``, a
script) every page builds its own.
"""

from __future__ import annotations

import logging
import threading

log = logging.getLogger("vibring.sessions")

_lock = threading.Lock()
_spare: dict = {"page": None, "building": False, "pool": None, "build": None, "taken": 0}


def enable(pool, build) -> None:
    """Keep one page built ahead with ``build()`` on ``pool`` (an executor); build it now."""
    with _lock:
        _spare.update(pool=pool, build=build)
    refill()


def disable() -> None:
    """Stop building ahead and drop the page kept (tests; a server stopping)."""
    with _lock:
        _spare.update(pool=None, build=None, page=None)


def plain(query: dict, design_keys, map_keys) -> bool:
    """Whether a link's ``query`` sets nothing a page is built from (only then a page built
    ahead is the visitor's page)."""
    return not (set(query) & (set(design_keys) | set(map_keys)))


def take():
    """The page built ahead (then build the next), or ``None`` if none is ready."""
    with _lock:
        page, _spare["page"] = _spare["page"], None
        if page is not None:
            _spare["taken"] += 1
    refill()
    return page


def taken() -> int:
    """Pages served from the ones built ahead since the process started."""
    return _spare["taken"]


def ready() -> bool:
    return _spare["page"] is not None


def refill() -> None:
    """Build the next page ahead on the pool unless one is kept or being built."""
    with _lock:
        pool, build = _spare["pool"], _spare["build"]
        if pool is None or _spare["building"] or _spare["page"] is not None:
            return
        _spare["building"] = True

    def run():
        page = None
        try:
            page = build()
        except Exception:  # never the visitor's problem: they build their own
            log.exception("building a page ahead failed")
        finally:
            with _lock:
                _spare["building"] = False
                if _spare["pool"] is pool:  # not disabled meanwhile
                    _spare["page"] = page

    try:
        pool.submit(run)
    except RuntimeError:  # the pool has shut down (the server stopping)
        with _lock:
            _spare["building"] = False
