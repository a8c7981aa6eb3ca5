"""The websocket route, bounded: what a browser's socket may cost the server and learn from it.

Bokeh serves each page's socket at ``/ws`` (:class:`bokeh.server.views.ws.WSHandler`) and
creates a missing session when one connects, so before this a forged or replayed token
skipped the page route's admission (``--max-sessions 5``: 12 forged sockets, 12 sessions);
one socket could send thousands of events a second, stalling every other session on the one
thread; and a malformed message was answered with an ERROR holding the server's traceback
and absolute paths, and logged whole with its content. :class:`BoundedSocket` is mixed into it
on Bokeh's documented route table (:data:`bokeh.server.urls.per_app_patterns`, where Panel
puts its own subclass) and:

* admits a session the socket would *create* as the page route admits a page
  (:func:`app.serve.sessions.admit`: the session cap and the per-client build rate), and never
  rebuilds a session whose page has come and gone (:func:`app.serve.sessions.has_left`): such a
  socket is closed with code 1008 and one log line;
* meters each socket's messages (a token bucket of :data:`RATE_FRAGMENTS_PER_S` fragments a
  second, :data:`BURST_FRAGMENTS` at once): beyond it the socket's next message waits
  (backpressure on that socket alone, nothing dropped: a Bokeh message is several fragments);
* sends each message's frames as they are written (``TCP_NODELAY``, Tornado's
  :meth:`~tornado.websocket.WebSocketHandler.set_nodelay`, which neither Bokeh nor Panel
  calls): a Bokeh message is several frames, and with Nagle's algorithm on, a frame after the
  first could wait for the browser's delayed acknowledgement (a browser sets no-delay on its
  own side). Headless Chromium, κ key → painted, presses 150 ms apart (as
  ``benchmarks/room.py``'s page): p50 135 → 118 ms (``benchmarks/paint.py --gap-ms 150``,
  against bc22742; one page alone, four runs each way: 129-147 → 103-126 ms); presses 40 ms
  apart (``paint.py``'s default): 119 → 117 ms, no change seen;
* sends ERROR replies without the traceback and with a fixed text;
* and the log gets one line per refused message, at most one a connection every
  :data:`LOG_EVERY_S` (:class:`OneLineRefusals`, a :class:`logging.Filter`).
"""

from __future__ import annotations

import asyncio
import contextvars
import logging
import time

from bokeh.util.token import get_session_id

log = logging.getLogger("vibring.sessions")

#: Fragments a socket may send a second, sustained (a Bokeh message is three or more; a
#: slider dragged fast sends ~60 messages a second, well inside this).
RATE_FRAGMENTS_PER_S = 300.0
#: Fragments a socket may send at once before the rate applies.
BURST_FRAGMENTS = 300.0
#: At most one log line a connection this often [s] about its refused messages.
LOG_EVERY_S = 10.0
#: The text of every ERROR the browser gets (never a traceback or a server path).
ERROR_TEXT = "the server could not use this message"
#: WebSocket close code for a refused session (RFC 6455: policy violation).
CLOSE_REFUSED = 1008

#: The connection a log record comes from (set while its message is handled).
_connection: contextvars.ContextVar = contextvars.ContextVar("vibring_connection", default=None)


def session_id_of(request) -> str | None:
    """The session id a socket asks for, from its ``Sec-WebSocket-Protocol`` header
    (``bokeh, TOKEN``), or ``None`` when there is none to read."""
    header = request.headers.get("Sec-WebSocket-Protocol", "")
    parts = [p.strip() for p in header.split(",")]
    if len(parts) != 2 or parts[0] != "bokeh":
        return None
    try:
        return get_session_id(parts[1])
    except Exception:  # a malformed token: Bokeh refuses it itself
        return None


class Bucket:
    """A token bucket: :meth:`wait` says how long to wait before ``cost`` more is spent."""

    def __init__(self, rate: float, burst: float, now: float | None = None):
        self.rate, self.burst = rate, burst
        self.level = burst
        self.stamp = time.monotonic() if now is None else now

    def wait(self, cost: float = 1.0, now: float | None = None) -> float:
        now = time.monotonic() if now is None else now
        self.level = min(self.burst, self.level + (now - self.stamp) * self.rate)
        self.stamp = now
        self.level -= cost
        return 0.0 if self.level >= 0.0 else -self.level / self.rate


class Connection:
    """What one socket has done: its bucket and its last log line."""

    def __init__(self, client: str):
        self.client = client
        self.bucket = Bucket(RATE_FRAGMENTS_PER_S, BURST_FRAGMENTS)
        self.logged_at = -float("inf")
        self.suppressed = 0
        self.throttled = 0

    def may_log(self, now: float | None = None) -> bool:
        now = time.monotonic() if now is None else now
        if now - self.logged_at >= LOG_EVERY_S:
            self.logged_at = now
            return True
        self.suppressed += 1
        return False


class BoundedSocket:
    """Mixed in before the socket handler the route table holds (Panel's subclass of
    Bokeh's): admission, a message budget and no traceback sent."""

    @staticmethod
    def admit(request):
        """``None`` or ``(status, html)``: the server's admission (:func:`install` sets it to
        :func:`app.serve.sessions.admit` with the server's :class:`~app.serve.config.ServerConfig`)."""
        from app.serve import sessions

        return sessions.admit(request)

    def open(self, *args, **kwargs):
        from app.serve import sessions

        self.set_nodelay(True)  # each frame sent as written (see the module's docstring)
        session_id = session_id_of(self.request)
        self._vibring = Connection(self.request.remote_ip or "?")
        if session_id is not None and not self._session_exists(session_id):
            if sessions.has_left(session_id):
                log.warning("socket refused: session %s has closed; it is not rebuilt",
                            session_id[:12])
                self.close(CLOSE_REFUSED, "this session has closed: reload the page")
                return None
            refused = self.admit(self.request)
            if refused is not None:
                log.warning("socket refused: it would create a session the server does not "
                            "admit (%s)", self._vibring.client)
                self.close(CLOSE_REFUSED, "server busy: reload the page in a while")
                return None
        return super().open(*args, **kwargs)

    def _session_exists(self, session_id: str) -> bool:
        return any(s.id == session_id for s in self.application_context.sessions)

    async def on_message(self, fragment):
        connection = getattr(self, "_vibring", None)
        if connection is not None:
            delay = connection.bucket.wait()
            if delay > 0.0:
                connection.throttled += 1
                if connection.may_log():
                    log.warning("socket of %s throttled: over %g messages' fragments a "
                                "second (%d waited so far)", connection.client,
                                RATE_FRAGMENTS_PER_S, connection.throttled)
                await asyncio.sleep(delay)
        token = _connection.set(connection)
        try:
            return await super().on_message(fragment)
        finally:
            _connection.reset(token)

    async def send_message(self, message):
        if getattr(message, "msgtype", None) == "ERROR":  # no traceback, no server path
            message = type(message)(message.header, message.metadata,
                                    {"text": ERROR_TEXT, "traceback": None})
        return await super().send_message(message)


class OneLineRefusals(logging.Filter):
    """Bokeh's error records while a browser's message is handled (:class:`BoundedSocket`
    marks them) as one line without a traceback or the message's content, at most one a
    connection every :data:`LOG_EVERY_S` (the rest counted in the next line); every other
    record as Bokeh wrote it."""

    def filter(self, record: logging.LogRecord) -> bool:
        connection = _connection.get()
        if record.levelno < logging.ERROR or connection is None:
            return True  # not about a browser's message: as Bokeh wrote it
        error = record.exc_info[1] if record.exc_info else None
        what = f"{type(error).__name__}: {error}" if error is not None else record.getMessage()
        what = " ".join(what.split())[:160]
        if not connection.may_log():
            return False
        record.exc_info = record.exc_text = None
        record.stack_info = None
        extra = ""
        if connection.suppressed:
            extra = f"; {connection.suppressed} more since the last line"
            connection.suppressed = 0
        record.msg, record.args = ("refused a message from %s (%s)%s",
                                   (connection.client, what, extra))
        return True


#: The loggers that wrote a refused message whole, with its traceback.
REFUSAL_LOGGERS = ("bokeh.server.protocol_handler", "bokeh.server.views.ws",
                   "bokeh.server.session", "bokeh.server.connection")


def install(admit) -> None:
    """Serve ``/ws`` with the route table's handler and :class:`BoundedSocket` mixed in
    (before the server is made), admitting a session it would create by ``admit(request)``
    (the page route's admission), and filter Bokeh's refusal records (idempotent; ``admit``
    replaced)."""
    import panel.io.server  # noqa: F401  (Panel puts its socket handler on the table)
    from bokeh.server.urls import per_app_patterns

    for i, (pattern, handler, *rest) in enumerate(per_app_patterns):
        if pattern == r"/ws":
            if not issubclass(handler, BoundedSocket):
                handler = type("BoundedWSHandler", (BoundedSocket, handler), {})
                per_app_patterns[i] = (pattern, handler, *rest)
            handler.admit = staticmethod(admit)
            break
    else:
        raise RuntimeError("bokeh.server.urls.per_app_patterns has no r'/ws' route")
    for name in REFUSAL_LOGGERS:
        logger = logging.getLogger(name)
        if not any(isinstance(f, OneLineRefusals) for f in logger.filters):
            logger.addFilter(OneLineRefusals())
