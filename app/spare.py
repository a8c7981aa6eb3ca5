"""The next page, built ahead while anyone is on the server.

A join built the page's Python side (the :class:`~app.explorer.Explorer`: ~300 Panel objects,
its first spectra, map, sensitivities and checks) and then its ~480 Bokeh models: ~1.5 s of
the server's CPU on this machine, more under load, all of it while the new user waits. None
of it depends on the session, only on the link's query: so once a page has been built, the
session-build thread builds the whole next page for the same query, into a document of its
own (:func:`app.internals.build_ahead`), and the next session with that query is handed that
document (:func:`app.internals.install_pages_built_ahead`). A room opening one link joins at
the cost of sending the page. The spare is built in the time between joins, on the thread
that builds pages (so it never runs beside a join's build: a join that arrives meanwhile
waits for it, then takes it).

Up to :data:`SPARES` pages per process, for the most recent query, built one after another.
Once built, a page's objects are moved out of
the collector's sight (:func:`app.memory.freeze_built_objects`, as for a page just built):
otherwise every full collection would walk its ~50 000 objects while it waits. They are
dropped when the last session closes: an idle server holds no explorer (the soak test counts
them), and the first page after a quiet spell is built whole, as before.
"""

from __future__ import annotations

import logging
import threading

from app import internals
from app.memory import freeze_built_objects

log = logging.getLogger("vibring.sessions")

#: Whether spares are built (``vibring serve --no-spare``: no).
ENABLED = True
#: Pages kept built ahead for the latest link. Two: behind a balancer that sends new users to
#: the process with the fewest (``least_conn``), one process may get every join, one every
#: 4 s in the room benchmark, and a page's build under that load took 3-4 s; with one spare,
#: a join came while the next was being built and waited up to 1.8 s for it. A page built
#: ahead holds ~5 MB.
SPARES = 2
_lock = threading.Lock()
#: ``pages``: the spares, oldest first; ``pending``: ``(key, future)`` of the build under
#: way, if any.
_spare: dict = {"key": None, "pages": [], "pending": None, "generation": 0, "taken": 0,
                "built": 0}


def query_key(query: dict | None) -> tuple:
    """A hashable form of a link's query (``pn.state.session_args``: name → list of bytes)."""
    return tuple(sorted((name, tuple(v) if isinstance(v, list) else v)
                        for name, v in (query or {}).items()))


class PageAhead:
    """A page built ahead (:func:`app.internals.build_ahead`): its document, and
    :meth:`release` to free it if no session takes it."""

    def __init__(self, doc):
        self.doc = doc

    def release(self) -> None:
        internals.discard_built_ahead(self.doc)


def page_builder(session_context):
    """``build(query)`` for :func:`prepare`: the next page for a request like
    ``session_context``'s (which has the same query)."""
    return lambda query: PageAhead(internals.build_ahead(session_context))


def take_document(arguments: dict | None):
    """The document of the page built ahead for a new session's query ``arguments``, or
    ``None``; a :class:`concurrent.futures.Future` instead while that page is being built (to
    wait for, then ask again). For :func:`app.internals.install_pages_built_ahead`."""
    page = take(arguments)
    if page is None:
        return pending(arguments)
    return page.doc


def take(query: dict | None):
    """The page built ahead for ``query`` (it is no longer the spare), or ``None``: none
    ready, or built for another query."""
    key = query_key(query)
    with _lock:
        if not _spare["pages"] or _spare["key"] != key:
            return None
        page = _spare["pages"].pop(0)
        _spare["taken"] += 1
        return page


def prepare(query: dict | None, build, open_sessions) -> bool:
    """Build ``build(query)`` (a :class:`PageAhead`, or anything with its ``release()``)
    ahead on the session-build thread, as the next spare (and then more, up to
    :data:`SPARES`); returns whether a build was queued (not where pages are built on the
    server's own thread, nor while one is being built or :data:`SPARES` wait for this query).

    ``open_sessions()`` is asked again before and after the build: nothing is kept for a
    server that everyone has left meanwhile.
    """
    from app.internals import build_pool

    pool = build_pool()
    if pool is None or not ENABLED:
        return False
    key = query_key(query)
    with _lock:
        if _spare["pending"] is not None or (len(_spare["pages"]) >= SPARES
                                             and _spare["key"] == key):
            return False
        generation = _spare["generation"]
        _spare["pending"] = (key, pool.submit(_build, key, query, build, open_sessions,
                                              generation))
    return True


def pending(query: dict | None):
    """The build (a :class:`concurrent.futures.Future`) of a spare for ``query`` that is under
    way, or ``None``. A join that arrives meanwhile waits for it and takes it: its own build
    would queue behind it on the one build thread anyway."""
    key = query_key(query)
    with _lock:
        pending = _spare["pending"]
        return pending[1] if pending is not None and pending[0] == key else None


def _build(key, query, build, open_sessions, generation) -> None:
    page = None
    try:
        if open_sessions() > 0:
            from app.cards import built_under_lock

            page = built_under_lock(build, query)
    except Exception:  # a spare is an optimisation: the next page is built whole instead
        log.exception("the next page could not be built ahead")
    replaced = []
    with _lock:
        _spare["pending"] = None
        kept = (page is not None and _spare["generation"] == generation
                and open_sessions() > 0)
        if kept:
            if _spare["key"] != key:  # the latest link's spares replace another link's
                replaced, _spare["pages"] = _spare["pages"], []
            _spare["key"] = key
            _spare["pages"].append(page)
            _spare["built"] += 1
        more = kept and len(_spare["pages"]) < SPARES
    if kept:  # out of the collector's sight, as a page just built (app.memory)
        freeze_built_objects()
    elif page is not None:  # everyone left meanwhile
        page.release()
    for old in replaced:
        old.release()
    if more:
        prepare(query, build, open_sessions)


def drop() -> None:
    """Forget the spare, and any being built (the last session has closed); each is released
    (``release()``: what would keep it alive, so that the collection frees it)."""
    with _lock:
        _spare["generation"] += 1
        pages, _spare["pages"] = _spare["pages"], []
        _spare["key"] = None
    for page in pages:
        page.release()


def drop_if_idle() -> None:
    """:func:`drop` once no session is open in this process (the last one has closed)."""
    from app import sessions

    if sessions.open_sessions() == 0:
        drop()


def counts() -> dict:
    """``{"built": …, "taken": …, "ready": …, "spares": …, "building": …}``: spares built and
    taken since the process started, whether one is ready now and how many, and whether one
    is being built."""
    with _lock:
        return {"built": _spare["built"], "taken": _spare["taken"],
                "ready": bool(_spare["pages"]), "spares": len(_spare["pages"]),
                "building": _spare["pending"] is not None}
