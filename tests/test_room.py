"""A room full of users: admission limits with a clear "server busy" page, sessions logged,
frozen clients dropped by the ping timeout, and a points cap that keeps a step's bytes sane."""

import logging
import re
import socket
import time
import urllib.error
import urllib.request

import pytest
from bokeh.util.token import get_session_id

from app.serve import sessions
from app.serve.config import ServerConfig
from app.ui.explorer import Explorer
from app.headless import served_explorer
from app.ui.state import MAX_POINTS
from vibring_core import Design
from websocket_support import (PAGE_THREAD, closed_by_server, open_websocket, protocol_page,
                               report_painted, session_token)


#: Each test here starts a real server, or runs beside tests that do.
pytestmark = pytest.mark.server


def _status(url):
    try:
        with urllib.request.urlopen(url, timeout=30) as r:
            return r.status, r.read().decode(), dict(r.headers)
    except urllib.error.HTTPError as e:
        with e:  # its socket closed here, not left to the collector
            return e.code, e.read().decode(), dict(e.headers)


@pytest.fixture
def fresh_admission():
    sessions.reset()
    yield
    sessions.reset()


def test_one_client_looping_page_views_gets_a_busy_page(fresh_admission, monkeypatch):
    """A script looping ``GET /`` builds at most the cap of sessions per window; the rest get
    503 with Retry-After and a page that retries by itself; the server stays live."""
    # A window far longer than three builds take on a loaded CI machine (10 s by default:
    # three builds once took longer than that there, and the first left the window).
    config = ServerConfig(max_builds_per_client=3, build_window_s=120.0)
    with served_explorer(config=config) as url:
        answers = [_status(url + "/") for _ in range(5)]
        assert [a[0] for a in answers] == [200, 200, 200, 503, 503]
        status, page, headers = answers[-1]
        assert headers["Retry-After"] == "5"
        assert "The explorer is busy" in page and 'http-equiv="refresh"' in page
        assert "127.0.0.1 opened 3 pages in the last 120 s" in page
        assert _status(url + "/liveness")[0] == 200
        config.build_window_s = 0.5  # (the server reads its config at each admission)
        time.sleep(0.6)  # the window moves on: the client may open a page again
        assert _status(url + "/")[0] == 200


def test_the_session_cap_answers_busy_beyond_it(fresh_admission, monkeypatch):
    """At the cap a page view is refused (the open count is the process's: patched here, as
    other tests' servers open and close sessions meanwhile)."""

    class Request:
        remote_ip = "192.0.2.7"

    config = ServerConfig(max_sessions=5)
    monkeypatch.setitem(sessions._open, "count", 4)
    assert sessions.admit(Request(), config) is None
    monkeypatch.setitem(sessions._open, "count", 5)
    status, page = sessions.admit(Request(), config)
    assert status == 503 and "5 sessions are open, the most this server holds" in page
    assert 'content="30"' in page  # a full server: retry in 30 s


def test_the_busy_page_escapes_the_client_address(fresh_admission, monkeypatch):
    class Request:
        remote_ip = "<script>alert(1)</script>"

    config = ServerConfig(max_builds_per_client=1)
    assert sessions.admit(Request(), config, now=0.0) is None
    status, page = sessions.admit(Request(), config, now=1.0)
    assert status == 503 and "<script>" not in page and "&lt;script&gt;" in page


@pytest.mark.parametrize("options, message", [
    ({"max_sessions": 0}, r"max_sessions must be in \[1, inf\); got 0"),
    ({"max_builds_per_client": -1}, r"max_builds_per_client must be in \[1, inf\); got -1"),
])
def test_bad_admission_limits_are_refused(options, message):
    from app.serve.server import make_server

    with pytest.raises(ValueError, match=message):
        make_server(5999, **options)


def test_sessions_are_logged_with_their_count(fresh_admission, caplog):
    caplog.set_level(logging.INFO, logger="vibring.sessions")
    with served_explorer(unused_session_lifetime_milliseconds=500,
                         check_unused_sessions_milliseconds=200) as url:
        assert _status(url + "/")[0] == 200
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and not any(
                "session closed" in r.getMessage() for r in caplog.records):
            time.sleep(0.2)
    messages = [r.getMessage() for r in caplog.records if r.name == "vibring.sessions"]
    assert any(re.fullmatch(r"session opened \(\d+ open\)", m) for m in messages), messages
    assert any(re.fullmatch(r"session closed \(\d+ open\)", m) for m in messages), messages


def _frozen_socket(url: str) -> socket.socket:
    """A websocket handshake done by hand, then never read again: a frozen tab (no pongs)."""
    status, sock = open_websocket(url)
    if not status.startswith(b"HTTP/1.1 101"):
        sock.close()
        raise AssertionError(status)
    return sock


def test_a_frozen_client_is_dropped_by_the_ping_timeout(fresh_admission):
    """The server pings; a client that never answers is disconnected after the timeout
    (before, a frozen tab kept its session forever)."""
    with served_explorer(websocket_ping_interval=0.5, websocket_ping_timeout=1.5) as url:
        sock = _frozen_socket(url)
        try:
            time.sleep(3.0)  # frozen: nothing read, no pong sent
            closed, received = closed_by_server(sock, 10.0)
            assert closed, "the server kept the frozen connection open"
            assert b"\x89" in received  # it was pinged (opcode 9) before it was dropped
        finally:
            sock.close()


def test_a_page_gone_frees_its_session_at_the_next_check(fresh_admission):
    """A tab killed (its socket dropped, no close frame) frees its session within about a
    second of the server's check, not after the 15 s a page still loading is given."""
    from app.serve.server import CHECK_UNUSED_SESSIONS_MS, UNUSED_SESSION_LIFETIME_MS

    with served_explorer() as url:
        token = session_token(url)
        session_id = get_session_id(token)
        status, sock = open_websocket(url, token=token)
        assert status.startswith(b"HTTP/1.1 101"), status
        time.sleep(0.5)
        assert not sessions.was_closed(session_id)
        sock.close()  # killed: the kernel drops the connection
        gone = time.monotonic()
        while not sessions.was_closed(session_id) and time.monotonic() - gone < 15:
            time.sleep(0.05)
        freed_after = time.monotonic() - gone
    # by its id: the count of closed sessions also moves with an earlier test's sessions
    assert sessions.was_closed(session_id), "the killed page's session stayed"
    assert freed_after < CHECK_UNUSED_SESSIONS_MS / 1e3 + 1.5 < UNUSED_SESSION_LIFETIME_MS / 1e3


def test_the_explorer_caps_points_with_a_clear_message():
    explorer = Explorer()
    outcome = explorer.state.apply({"points": 100_000})
    assert outcome.rejected == {"points": f"points must be in [2, {MAX_POINTS}] in the explorer "
                                          "(the command line computes up to 100000); got "
                                          "100000"}
    assert explorer.state.design.points == 2001
    assert explorer.state.apply({"points": MAX_POINTS}).changed == ("points",)
    linked = Explorer(query={"points": "50000"})
    assert linked.state.design.points == 2001
    assert "points must be in [2, 10001] in the explorer" in linked.state.errors["points"]


def test_a_slider_step_goes_out_as_one_message(monkeypatch):
    """A κ step from a page: the plots and the headline go to the page in one message (each
    message costs a pass over every model of the document), and nothing is echoed to the
    slider that sent it."""
    import threading

    from bokeh.protocol.messages.patch_doc import patch_doc

    from app.patches.bokeh import install_lean_patch_serializer

    install_lean_patch_serializer()  # the server's own create (as make_server installs it)
    sent = []
    create = patch_doc.create.__func__

    def recording(cls, events, **metadata):
        if threading.current_thread().name != PAGE_THREAD:  # the server's, not the page's
            sent.append({type(getattr(e, "model", None)).__name__ for e in events})
        return create(cls, events, **metadata)

    monkeypatch.setattr(patch_doc, "create", classmethod(recording))
    answered = threading.Event()
    from app.ui.controls import label

    kappa_label = label(Design.param["kappa"])

    def step(session, loop):
        doc = session.document
        slider = next(m for m in doc.models if getattr(m, "label", None) == kappa_label
                      and hasattr(m, "step"))
        head = next(m for m in doc.models if type(m).__name__ == "HTML"
                    and "peak-ft" in str(getattr(m, "text", "")))

        def changed(attr, old, new):
            answered.set()
            loop.call_later(0.1, session.close)

        def move():
            sent.clear()
            slider.value = 0.71

        head.on_change("text", changed)
        loop.call_later(1.0, move)

    with served_explorer() as url:
        protocol_page(url, step)
    assert answered.is_set(), "the κ step was never answered"
    carrying = [models for models in sent if "ColumnDataSource" in models]
    assert len(carrying) == 1 and sent[0] is carrying[0], sent
    assert {"ColumnDataSource", "HTML"} <= carrying[0], carrying
    assert not any("NumberSlider" in name for name in carrying[0]), carrying  # no echo


def test_a_page_s_update_is_answered_while_another_page_s_rest_is_still_being_built():
    """A page's rest (what is below the fold) is built after its first paint a step at a time,
    the server's loop free between steps: another page's κ step sent just after that paint
    is answered before the rest has all arrived. Built in one piece (~0.4 s here idle, twice
    that loaded), the answer came after all of it: each join held every other user of the
    process that long (``benchmarks/room.py``)."""
    import asyncio
    import threading

    from bokeh.client import pull_session
    from bokeh.events import DocumentReady
    from tornado.ioloop import IOLoop

    from app.ui.controls import label

    kappa_label = label(Design.param["kappa"])
    seen: dict = {"painted": None, "answered": None, "grew": []}
    first_ready, first_loop = threading.Event(), {}

    def paint(session):
        session.document.callbacks.send_event(DocumentReady())
        report_painted(session)

    def page(url, body):  # a page of its own, on a thread and loop of its own
        asyncio.set_event_loop(asyncio.new_event_loop())
        loop = IOLoop.current()
        session = pull_session(url=url + "/", io_loop=loop)
        body(session, loop)
        loop.call_later(9.0, session.close)
        session._connection.loop_until_closed()

    def first(session, loop):
        paint(session)
        doc = session.document
        slider = next(m for m in doc.models
                      if getattr(m, "label", None) == kappa_label and hasattr(m, "step"))
        head = next(m for m in doc.models if type(m).__name__ == "HTML"
                    and "peak-ft" in str(getattr(m, "text", "")))
        head.on_change("text", lambda attr, old, new: seen.__setitem__("answered",
                                                                        time.monotonic()))
        first_loop.update(loop=loop, move=lambda: setattr(slider, "value", 0.71))
        first_ready.set()

    def second(session, loop):
        doc, count = session.document, {"models": len(session.document.models)}

        def counted():  # (once the patch is applied: the client adds its models after)
            if len(doc.models) > count["models"]:
                count["models"] = len(doc.models)
                seen["grew"].append(time.monotonic())

        doc.on_change(lambda event: loop.add_callback(counted))

        def join():
            paint(session)  # this page reports its paint: its rest is built now
            seen["painted"] = time.monotonic()
            other = first_loop["loop"]  # and the first page moves κ 50 ms later
            other.add_callback(lambda: other.call_later(0.05, first_loop["move"]))

        first_ready.wait(60)
        loop.call_later(3.0, join)  # the first page's own rest long done

    with served_explorer() as url:
        threads = [threading.Thread(target=page, args=(url, body), daemon=True,
                                    name=PAGE_THREAD) for body in (first, second)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(timeout=60)
    assert seen["answered"] is not None, "the κ step was never answered"
    assert len(seen["grew"]) >= 4, seen["grew"]  # the rest arrived in steps
    assert seen["painted"] < seen["answered"] < seen["grew"][-1], seen
