"""Who is on the server: the count of open sessions (logged as they open and close), and the
admission of a new page: a cap on open sessions and on page builds per client, answered with
a short "server busy" page instead of a hang.

A page view builds a whole session (~1.3 s of the server's one thread on this machine), so
one client looping ``GET /`` would stall every open session's updates; the cap per client
bounds that, the cap on sessions bounds memory. Both answer 503 with ``Retry-After`` and a
page that retries by itself.
"""

from __future__ import annotations

import collections
import html
import logging
import threading
import time

from app.serve.config import ServerConfig

log = logging.getLogger("vibring.sessions")

BUSY_PAGE = """<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta http-equiv="refresh" content="{retry}">
<title>vibring: server busy</title></head><body style="font-family: sans-serif">
<h1>The explorer is busy</h1><p>{reason}. This page tries again in {retry} s.</p>
</body></html>"""

_lock = threading.Lock()
_open = {"count": 0, "opened": 0, "closed": 0}
_builds: dict[str, list[float]] = {}
#: The open sessions: id → the event loop of the server that serves them (a test's threaded
#: server counts its own closed when it stops, :func:`open_on`).
_open_ids: dict[str, object] = {}
#: The ids of the sessions closed last (most recent last), for whoever needs to know that one
#: session in particular has gone (the count alone moves with every other session's close).
_closed_ids: collections.deque[str] = collections.deque(maxlen=1000)
#: Sessions whose page has gone (its socket closed), by id → when [monotonic s]: never
#: rebuilt by a socket that comes with their token (:mod:`app.serve.websocket`). Kept for
#: :data:`LEFT_MEMORY_S`, longer than a session token lives (300 s), at most
#: :data:`LEFT_MAX` ids (the oldest forgotten first).
_left: collections.OrderedDict[str, float] = collections.OrderedDict()
LEFT_MEMORY_S = 600.0
LEFT_MAX = 100_000


def open_sessions() -> int:
    return _open["count"]


def closed_sessions() -> int:
    """Sessions closed since the process started."""
    return _open["closed"]


def was_closed(session_id: str) -> bool:
    """Whether the session ``session_id`` has closed (among the last 1000 closed)."""
    with _lock:
        return session_id in _closed_ids


def left(session_id: str, now: float | None = None) -> None:
    """Note that the page of ``session_id`` has gone (its socket closed)."""
    now = time.monotonic() if now is None else now
    with _lock:
        _left[session_id] = now
        _left.move_to_end(session_id)
        while _left and (len(_left) > LEFT_MAX
                         or now - next(iter(_left.values())) > LEFT_MEMORY_S):
            _left.popitem(last=False)


def has_left(session_id: str) -> bool:
    """Whether the page of ``session_id`` came and has gone (see :func:`left`)."""
    with _lock:
        return session_id in _left


def opened(session_id: str | None = None, loop=None) -> None:
    """Count (and log) a session opened: ``session_id``, served on the event loop ``loop``."""
    with _lock:
        _open["count"] += 1
        _open["opened"] += 1
        count = _open["count"]
        if session_id is not None:
            _open_ids[session_id] = loop
    log.info("session opened (%d open)", count)


def closed(session_id: str) -> None:
    with _lock:
        _open_ids.pop(session_id, None)
        _open["count"] = max(_open["count"] - 1, 0)
        _open["closed"] += 1
        _closed_ids.append(session_id)
        count = _open["count"]
    log.info("session closed (%d open)", count)


def open_on(loop) -> list[str]:
    """The ids of the sessions open on the server whose event loop is ``loop`` (an asyncio
    loop: a threaded server's ``asyncio_loop``)."""
    with _lock:
        return [session_id for session_id, own in _open_ids.items() if own is loop]


def session_loop(session_context):
    """The asyncio event loop of the server a session is served on (Bokeh's public
    ``server_context.application_context.io_loop``), or ``None``."""
    application = getattr(session_context.server_context, "application_context", None)
    io_loop = getattr(application, "io_loop", None)
    return getattr(io_loop, "asyncio_loop", io_loop)


def expire_when_left(doc) -> None:
    """Free ``doc``'s session as soon as its page has gone (its websocket closed: a tab
    closed, reloaded or killed), at the server's next check for unused sessions, instead of
    after the unused-session lifetime that a page still loading needs. A closed session does
    not come back (the page does not reconnect; a reload is a new session)."""
    context = doc.session_context

    def lost(event) -> None:
        left(context.id)
        session = getattr(context, "session", None)
        if session is not None:
            session.request_expiration()

    if context is not None:
        doc.on_event("connection_lost", lost)


def admit(request, config: ServerConfig | None = None,
          now: float | None = None) -> tuple[int, str] | None:
    """``None`` to build the page, else ``(status, html)`` to answer instead, by the limits of
    ``config`` (the server's; default :class:`~app.serve.config.ServerConfig`'s)."""
    config = ServerConfig() if config is None else config
    now = time.monotonic() if now is None else now
    window = config.build_window_s
    if _open["count"] >= config.max_sessions:
        log.warning("page refused: %d sessions open (the limit)", _open["count"])
        return 503, BUSY_PAGE.format(retry=config.retry_after_s * 6, reason=(
            f"{config.max_sessions} sessions are open, the most this server holds"))
    client = request.remote_ip or "?"
    with _lock:
        recent = [t for t in _builds.get(client, []) if now - t < window]
        if len(recent) >= config.max_builds_per_client:
            _builds[client] = recent
            refused = True
        else:
            recent.append(now)
            _builds[client] = recent
            refused = False
        if len(_builds) > 10_000:  # forget quiet clients
            for key in [k for k, v in _builds.items() if not v or now - v[-1] > window]:
                del _builds[key]
    if refused:
        log.warning("page refused: %s opened %d pages in %g s", client, len(recent), window)
        return 503, BUSY_PAGE.format(retry=config.retry_after_s, reason=(
            f"{html.escape(client)} opened {len(recent)} pages in the last "
            f"{window:g} s, the most one client may"))
    return None


def reset() -> None:
    """Forget the build history (tests)."""
    with _lock:
        _builds.clear()
        _left.clear()
