"""The websocket is bounded like the page route (the hostile-input issue, round 2): a socket
that would create a session is admitted as a page is, a session whose page has gone is never
rebuilt, the browser never gets a traceback or a server path, the log gets one line per
refused message (rate-limited per connection), and one socket's flood waits on its own.

Each starts a real ``vibring serve`` and talks to it over real sockets."""

import json
import re
import signal
import time

import pytest

from app.headless import free_port
from app.serve.websocket import BURST_FRAGMENTS, ERROR_TEXT, Bucket
from test_server import _serve
from websocket_support import (bokeh_message, forged_token, open_websocket, read_frames,
                               session_token)

pytestmark = pytest.mark.server

BAD_PATCH = {"events": [{"kind": "ModelChanged", "model": {"id": "p-bogus"}, "attr": "value",
                         "new": 0.5}]}


def _close_code(frames) -> int | None:
    """The code of the server's close frame among ``frames``, if it sent one."""
    close = [payload for opcode, payload in frames if opcode == 8]
    return int.from_bytes(close[0][:2], "big") if close else None


def _stop(proc) -> str:
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=30)
    return out


def test_forged_sockets_are_admitted_as_pages_are():
    """``--max-sessions 5 --max-builds-per-client 2``: 12 forged sockets opened 12 sessions
    before; now the per-client build rate admits 2 in its window, the rest are closed."""
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    proc = _serve(["--max-sessions", "5", "--max-builds-per-client", "2"], port)
    sockets, refused = [], 0
    try:
        for _ in range(12):
            status, sock = open_websocket(url, token=forged_token())
            sockets.append(sock)
            assert status == b"HTTP/1.1 101 Switching Protocols"
        for sock in sockets:
            frames, _ = read_frames(sock, 2.0)
            code = _close_code(frames)
            assert code in (None, 1008), frames
            refused += code == 1008
    finally:
        for sock in sockets:
            sock.close()
        out = _stop(proc)
    opened = re.findall(r"session opened \((\d+) open", out)
    assert len(opened) == 2, out  # the build rate's two; none beyond
    assert refused == 10
    assert out.count("socket refused: it would create a session") == 10


def test_a_session_whose_page_has_gone_is_never_rebuilt():
    """Signed ids: a token whose page connected and left rebuilt its session again and again
    for as long as it lived (300 s); now its socket is refused."""
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    proc = _serve(["--session-ids", "signed"], port, {"BOKEH_SECRET_KEY": "s" * 44})
    try:
        token = session_token(url)
        status, sock = open_websocket(url, token=token)
        assert status == b"HTTP/1.1 101 Switching Protocols"
        frames, _ = read_frames(sock, 2.0)
        assert any(b'"ACK"' in payload for _, payload in frames)
        sock.close()
        time.sleep(3.0)  # the server notices the page has gone and drops its session
        for _ in range(3):
            status, sock = open_websocket(url, token=token)
            with sock:
                frames, _ = read_frames(sock, 2.0)
            assert _close_code(frames) == 1008, frames
            assert b"this session has closed: reload the page" in frames[-1][1]
    finally:
        out = _stop(proc)
    assert len(re.findall(r"session opened", out)) == 1, out
    assert out.count("socket refused: session") == 3


def test_a_malformed_message_gets_no_traceback_and_one_log_line():
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    proc = _serve([], port)
    try:
        status, sock = open_websocket(url)
        with sock:
            read_frames(sock, 1.0)  # the ACK
            for i in range(20):
                sock.sendall(bokeh_message("PATCH-DOC", BAD_PATCH, msgid=f"m{i}"))
            frames, _ = read_frames(sock, 3.0)
    finally:
        out = _stop(proc)
    replies = [json.loads(p) for op, p in frames if op == 1 and p.startswith(b'{"text"')]
    assert len(replies) == 20
    assert all(r == {"text": ERROR_TEXT, "traceback": None} for r in replies)
    received = b"".join(p for _, p in frames)
    assert b"Traceback" not in received and b"site-packages" not in received
    assert b".py" not in received
    refusals = re.findall(r"refused a message from 127\.0\.0\.1 \(([^\n]*)\)", out)
    assert len(refusals) == 1, out  # one line for the connection in 10 s, not 20
    assert refusals[0].startswith("UnknownReferenceError")
    assert "Traceback" not in out and "p-bogus" in refusals[0]


def test_one_sockets_flood_waits_while_another_page_is_answered():
    """3000 messages sent at once on one socket: past its burst they wait their turn on that
    socket; another page's request is answered meanwhile within a second."""
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    proc = _serve([], port)
    try:
        status, flood = open_websocket(url)
        other_status, other = open_websocket(url)
        with flood, other:
            read_frames(flood, 1.0)
            read_frames(other, 1.0)
            flood.sendall(b"".join(bokeh_message("SERVER-INFO-REQ", {}, msgid=f"f{i}")
                                   for i in range(3000)))
            time.sleep(0.5)
            started = time.monotonic()
            other.sendall(bokeh_message("SERVER-INFO-REQ", {}, msgid="other"))
            answered = None
            deadline = started + 10
            seen = b""
            while time.monotonic() < deadline and answered is None:
                other.settimeout(0.2)
                try:
                    seen += other.recv(65536)
                except TimeoutError:
                    continue
                if b'"reqid": "other"' in seen or b'"reqid":"other"' in seen:
                    answered = time.monotonic() - started
            frames, _ = read_frames(flood, 1.0)
    finally:
        out = _stop(proc)
    assert answered is not None and answered < 1.0, answered
    replies = sum(1 for _, p in frames if b"SERVER-INFO-REPLY" in p)
    # 3000 × 3 fragments at 300 a second: after ~2 s, ~200 + the burst's 100, not 3000
    assert 0 < replies < 1500, replies
    assert "throttled" in out


def test_the_bucket_lets_a_burst_through_then_the_rate():
    bucket = Bucket(rate=10.0, burst=5.0, now=0.0)
    assert [bucket.wait(now=0.0) for _ in range(5)] == [0.0] * 5
    assert bucket.wait(now=0.0) == pytest.approx(0.1)
    assert bucket.wait(now=1.0) == 0.0  # refilled
    assert BURST_FRAGMENTS >= 3 * 60  # a fast drag's second of messages fits the burst


def test_the_socket_sends_each_frame_as_written():
    """The socket handler (the explorer's mixin over a real Tornado websocket handler) turns
    Nagle's algorithm off on its connection: a Bokeh message is several frames, and a frame
    after the first waited for the browser's delayed acknowledgement (neither Bokeh nor Panel
    sets ``TCP_NODELAY``; Tornado leaves it off by default)."""
    import asyncio
    import socket
    import threading

    import tornado.web
    import tornado.websocket

    from app.serve.websocket import BoundedSocket

    seen = {}

    class Base(tornado.websocket.WebSocketHandler):
        def open(self):
            stream = self.ws_connection.stream
            seen["nodelay"] = stream.socket.getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY)

    class Handler(BoundedSocket, Base):
        pass

    port = free_port()
    ready, done = threading.Event(), threading.Event()

    def serve():
        async def main():
            app = tornado.web.Application([("/ws", Handler)])
            server = app.listen(port, address="127.0.0.1")
            ready.set()
            while not done.is_set():
                await asyncio.sleep(0.02)
            server.stop()

        asyncio.run(main())

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        assert ready.wait(10)
        status, sock = open_websocket(f"http://127.0.0.1:{port}", token="not-a-session")
        with sock:
            deadline = time.monotonic() + 10
            while "nodelay" not in seen and time.monotonic() < deadline:
                time.sleep(0.01)
        assert status == b"HTTP/1.1 101 Switching Protocols"
        assert seen.get("nodelay"), seen
    finally:
        done.set()
        thread.join(10)
