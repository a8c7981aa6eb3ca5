"""A websocket client done by hand on a plain socket, for the tests that need a misbehaving
client (a foreign origin, an over-large message, a frozen tab). Each socket is the caller's to
close, in a ``with`` block: Tornado's own client left refused or dropped connections' sockets to
the collector, whose ResourceWarning then surfaced in whichever later test it ran. And a
well-behaved page over Bokeh's own protocol client (:func:`protocol_page`)."""

import base64
import os
import re
import socket
import struct
import time
import urllib.request


def session_token(url: str) -> str:
    """The token of a new session of the explorer at ``url``, read from its page."""
    with urllib.request.urlopen(url + "/", timeout=30) as r:
        return re.search(r'"token":\s*"([^"]+)"', r.read().decode()).group(1)


def open_websocket(url: str, origin: str | None = None,
                   token: str | None = None) -> tuple[bytes, socket.socket]:
    """A new session's websocket handshake, as a browser at ``origin`` (default: the explorer's
    own) sends it, for the session of ``token`` (default: a new page's). Returns the server's
    status line and the connected socket."""
    token = token or session_token(url)
    host, port = url.removeprefix("http://").split(":")
    sock = socket.create_connection((host, int(port)), timeout=10)
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f"GET /ws HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
                  f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                  f"Sec-WebSocket-Version: 13\r\nOrigin: {origin or url}\r\n"
                  f"Sec-WebSocket-Protocol: bokeh, {token}\r\n\r\n").encode())
    head = b""
    while b"\r\n\r\n" not in head:
        chunk = sock.recv(1)
        if not chunk:
            break
        head += chunk
    return head.split(b"\r\n", 1)[0], sock


def text_frame(payload: bytes) -> bytes:
    """One masked text frame (RFC 6455 §5.2) carrying ``payload``; the mask is zero, so the
    payload goes as is."""
    n = len(payload)
    if n < 126:
        length = bytes([0x80 | n])
    elif n < 1 << 16:
        length = bytes([0x80 | 126]) + struct.pack(">H", n)
    else:
        length = bytes([0x80 | 127]) + struct.pack(">Q", n)
    return b"\x81" + length + b"\0\0\0\0" + payload


def closed_by_server(sock: socket.socket, seconds: float) -> tuple[bool, bytes]:
    """Read until the server closes the connection or ``seconds`` pass: whether it closed, and
    everything received."""
    deadline = time.monotonic() + seconds
    received = b""
    try:
        while (left := deadline - time.monotonic()) > 0:
            sock.settimeout(left)
            chunk = sock.recv(65536)
            if not chunk:
                return True, received
            received += chunk
    except (ConnectionResetError, BrokenPipeError):
        return True, received
    except TimeoutError:
        pass
    return False, received


#: The thread :func:`protocol_page` runs its page on (tests tell its messages from the server's).
PAGE_THREAD = "page"


def report_painted(session) -> None:
    """What a page reports once it has painted (the explorer's viewport), from a protocol
    client's ``session``: the server then sends what follows the first paint."""
    for model in list(session.document.models):
        if "painted" in model.properties() and "width" in model.properties():
            model.painted = True


def protocol_page(url: str, body, timeout: float = 60.0, drawn: bool = True,
                  painted: bool = False) -> None:
    """A page of the explorer at ``url`` over Bokeh's protocol client, drawn as a browser says
    ("document ready"; not with ``drawn=False``: a page still drawing) and, with ``painted``,
    painted as the page reports it (the server then sends what follows the first paint),
    on a thread and event
    loop of its own (Playwright may own this thread's): ``body(session, loop)`` runs once the
    document is pulled, then the client's loop until ``body`` (or a callback it scheduled)
    closes the session."""
    import asyncio
    import threading

    def run():
        from bokeh.client import pull_session
        from bokeh.events import DocumentReady
        from tornado.ioloop import IOLoop

        asyncio.set_event_loop(asyncio.new_event_loop())
        loop = IOLoop.current()
        session = pull_session(url=url + "/", io_loop=loop)
        if drawn:
            session.document.callbacks.send_event(DocumentReady())
        if painted:
            report_painted(session)
        body(session, loop)
        session._connection.loop_until_closed()

    client = threading.Thread(target=run, daemon=True, name=PAGE_THREAD)
    client.start()
    client.join(timeout=timeout)


def read_frames(sock: socket.socket, seconds: float) -> tuple[list[tuple[int, bytes]], bool]:
    """The server's frames (``(opcode, payload)``, unmasked as a server sends them) read for
    ``seconds`` or until it closes the connection; and whether it closed it."""
    _, data = closed_by_server(sock, seconds)
    closed = _ is True
    frames, i = [], 0
    while i + 2 <= len(data):
        opcode, n = data[i] & 0x0F, data[i + 1] & 0x7F
        i += 2
        if n == 126:
            n, i = struct.unpack(">H", data[i:i + 2])[0], i + 2
        elif n == 127:
            n, i = struct.unpack(">Q", data[i:i + 8])[0], i + 8
        if i + n > len(data):
            break
        frames.append((opcode, data[i:i + n]))
        i += n
    return frames, closed


def bokeh_message(msgtype: str, content: dict, msgid: str = "m1") -> bytes:
    """One Bokeh protocol message from a browser: its header, metadata and content as three
    text frames."""
    import json

    header = {"msgid": msgid, "msgtype": msgtype}
    return b"".join(text_frame(json.dumps(part).encode()) for part in (header, {}, content))


def forged_token(signed: bool = False, secret_key: bytes | None = None) -> str:
    """A session token for a session no page was served for (a forged one)."""
    from bokeh.util.token import generate_jwt_token, generate_session_id

    return generate_jwt_token(generate_session_id(), signed=signed, secret_key=secret_key,
                              expiration=300)
