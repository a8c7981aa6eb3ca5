"""The next page's explorer built ahead (``app.spare``): taken by the next page with the same
link, never by another link's, and dropped once everyone has left."""

import gc
import logging
import re
import threading
import time
import urllib.request
import weakref
from concurrent.futures import ThreadPoolExecutor

import pytest

from app import spare


@pytest.fixture
def build_thread(monkeypatch):
    """A real one-thread pool standing in for the server's session-build thread."""
    pool = ThreadPoolExecutor(1, thread_name_prefix="test-build")
    monkeypatch.setattr("app.internals.build_pool", lambda: pool)
    monkeypatch.setattr(spare, "ENABLED", True)
    monkeypatch.setattr(spare, "SPARES", 1)  # the policy of one; several: their own test
    spare.drop()
    yield pool
    pool.shutdown(wait=True)
    spare.drop()


class Page:
    """A stand-in for an explorer: counts its releases."""

    def __init__(self, query=None):
        self.query, self.released = query, 0

    def release(self):
        self.released += 1


def _built(pool) -> None:
    pool.submit(lambda: None).result(timeout=30)  # everything queued before has run


def test_a_spare_is_taken_once_and_only_for_its_own_link(build_thread):
    made = []
    build = lambda query: made.append(query) or Page(query)  # noqa: E731
    query = {"kappa": [b"0.5"]}
    assert spare.prepare(query, build, lambda: 1)
    _built(build_thread)
    assert spare.counts()["ready"]
    assert spare.take({"kappa": [b"0.6"]}) is None, "another link's page builds its own"
    assert spare.take({}) is None
    first = spare.take({"kappa": [b"0.5"]})
    assert first.query == query and made == [query]
    assert spare.take(query) is None, "a spare serves one page"
    spare.drop()
    assert first.released == 0, "a page taken is released by its own session"


def test_another_links_spare_replaces_the_last_one_which_is_released(build_thread):
    pages = []
    build = lambda query: pages.append(Page(query)) or pages[-1]  # noqa: E731
    assert spare.prepare({"kappa": [b"0.5"]}, build, lambda: 1)
    _built(build_thread)
    assert spare.prepare({"kappa": [b"0.6"]}, build, lambda: 1)
    _built(build_thread)
    assert [p.released for p in pages] == [1, 0], "the replaced spare is released"
    assert spare.take({"kappa": [b"0.5"]}) is None
    assert spare.take({"kappa": [b"0.6"]}) is pages[1]


def test_one_spare_is_built_at_a_time(build_thread):
    gate = threading.Event()
    build = lambda query: gate.wait(10) and Page()  # noqa: E731
    assert spare.prepare({}, build, lambda: 1)
    assert not spare.prepare({}, build, lambda: 1), "one is being built already"
    gate.set()
    _built(build_thread)
    assert not spare.prepare({}, build, lambda: 1), "one for this link is ready"
    assert spare.take({}) is not None


def test_nothing_is_kept_once_everyone_has_left(build_thread):
    """Dropped and released on the last close (released: Panel's link registry would keep
    it alive otherwise); a spare being built then is thrown away and released too; none is
    built for an empty server."""
    pages = []
    build = lambda query: pages.append(Page()) or pages[-1]  # noqa: E731
    assert spare.prepare({}, build, lambda: 1)
    _built(build_thread)
    spare.drop()
    assert [p.released for p in pages] == [1]
    gate = threading.Event()
    slow = lambda query: gate.wait(10) and build(query)  # noqa: E731
    assert spare.prepare({}, slow, lambda: 1)
    spare.drop()  # the last session closed while the spare was being built
    gate.set()
    _built(build_thread)
    assert not spare.counts()["ready"] and spare.take({}) is None
    assert [p.released for p in pages] == [1, 1]
    assert spare.prepare({}, build, lambda: 0)
    _built(build_thread)
    assert not spare.counts()["ready"] and len(pages) == 2, "nobody on the server: no build"


def test_the_spare_is_dropped_only_when_no_session_is_open(build_thread, monkeypatch):
    from app import sessions

    page = Page()
    assert spare.prepare({}, lambda query: page, lambda: 1)
    _built(build_thread)
    monkeypatch.setattr(sessions, "open_sessions", lambda: 2)
    spare.drop_if_idle()
    assert spare.counts()["ready"] and page.released == 0
    monkeypatch.setattr(sessions, "open_sessions", lambda: 0)
    spare.drop_if_idle()
    assert not spare.counts()["ready"] and page.released == 1


def test_a_failed_build_leaves_no_spare_and_the_next_can_be_built(build_thread, caplog):
    def broken(query):
        raise RuntimeError("boom")

    assert spare.prepare({}, broken, lambda: 1)
    _built(build_thread)
    assert not spare.counts()["ready"]
    assert "could not be built ahead" in caplog.text
    assert spare.prepare({}, Page, lambda: 1)
    _built(build_thread)
    assert spare.take({}) is not None


def test_without_a_build_thread_or_when_switched_off_nothing_is_built(monkeypatch):
    monkeypatch.setattr("app.internals.build_pool", lambda: None)
    assert not spare.prepare({}, Page, lambda: 1)
    pool = ThreadPoolExecutor(1)
    monkeypatch.setattr("app.internals.build_pool", lambda: pool)
    monkeypatch.setattr(spare, "ENABLED", False)
    assert not spare.prepare({}, Page, lambda: 1)
    pool.shutdown()


def test_a_join_during_the_build_waits_for_that_page(build_thread):
    """While a page is built ahead for a link, a session of that link is given the build to
    wait for (it would queue behind it on the one build thread anyway), then its page."""
    release = threading.Event()

    class Ahead(Page):
        doc = "the document"

    def slow(query):
        release.wait(30)
        return Ahead(query)

    assert spare.prepare({}, slow, lambda: 1)
    waiting = spare.take_document({})
    assert waiting is spare.pending({}) and not waiting.done()
    assert spare.pending({"kappa": [b"0.5"]}) is None, "another link's session does not wait"
    assert spare.take_document({"kappa": [b"0.5"]}) is None
    release.set()
    waiting.result(timeout=30)
    assert spare.pending({}) is None
    assert spare.take_document({}) == "the document"
    assert spare.take_document({}) is None, "a page serves one session"


def test_spares_are_built_one_after_another_up_to_their_number(build_thread, monkeypatch):
    """With room for two, a second page is built once the first is (one at a time, on the
    build thread), then no more; a page taken is built again; another link's pages replace
    both, and dropping releases every one."""
    monkeypatch.setattr(spare, "SPARES", 2)
    pages = []
    build = lambda query: pages.append(Page(query)) or pages[-1]  # noqa: E731
    query, built = {"kappa": [b"0.5"]}, spare.counts()["built"]
    assert spare.prepare(query, build, lambda: 1)
    assert _wait_for(lambda: spare.counts()["spares"] == 2 and not spare.counts()["building"])
    assert len(pages) == 2
    assert not spare.prepare(query, build, lambda: 1), "two wait for this link already"
    assert spare.take(query) is pages[0], "the oldest first"
    assert spare.prepare(query, build, lambda: 1), "one was taken: it is built again"
    assert _wait_for(lambda: spare.counts()["spares"] == 2 and not spare.counts()["building"])
    assert len(pages) == 3 and spare.counts()["built"] == built + 3
    assert spare.prepare({"kappa": [b"0.6"]}, build, lambda: 1)
    assert _wait_for(lambda: len(pages) == 5 and not spare.counts()["building"])
    assert [p.released for p in pages] == [0, 1, 1, 0, 0], "another link's pages replace them"
    assert spare.take(query) is None and spare.counts()["spares"] == 2
    spare.drop()
    assert [p.released for p in pages] == [0, 1, 1, 1, 1] and not spare.counts()["ready"]


def test_the_query_key_is_the_whole_link():
    assert spare.query_key({"b": [b"1"], "a": [b"2"]}) == spare.query_key(
        {"a": [b"2"], "b": [b"1"]})
    assert spare.query_key({"a": [b"2"]}) != spare.query_key({"a": [b"2", b"3"]})
    assert spare.query_key(None) == spare.query_key({}) == ()


def _wait_for(predicate, timeout=30.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.1)
    return False


def _open_until(url: str, leave: threading.Event, joined=None, drawn: bool = True) -> None:
    """A protocol page of ``url`` on a thread of its own, open until ``leave`` is set;
    ``joined(session)`` is called once it has its document (``drawn=False``: it never says
    it is drawn)."""
    from websocket_support import protocol_page

    def body(session, loop):
        if joined is not None:
            joined(session)

        def check():
            if leave.is_set():
                session.close()
            else:
                loop.call_later(0.2, check)

        check()

    threading.Thread(target=protocol_page, args=(url, body), kwargs={"drawn": drawn},
                     daemon=True).start()


@pytest.mark.browser
def test_the_next_page_is_built_once_a_page_is_sent_not_drawn():
    """The next join may come before this page's client has drawn it (a protocol client
    builds ~480 models, ~0.5-2 s): the next page is built ahead once this one has been sent."""
    from app import sessions
    from app.headless import served_explorer

    leave = threading.Event()
    with served_explorer(spare=True) as url:
        built = spare.counts()["built"]
        joined = []
        _open_until(url, leave, joined.append, drawn=False)
        assert _wait_for(lambda: joined), "the page was not sent"
        assert _wait_for(lambda: spare.counts()["built"] == built + 1), (
            "nothing built ahead for a page sent but not drawn")
        leave.set()
        assert _wait_for(lambda: sessions.open_sessions() == 0, 60)


@pytest.mark.browser
def test_a_served_room_joins_with_the_spare_and_leaves_no_explorer():
    """On a real server: the first page is built whole; once it is up, an explorer is built
    ahead and the next page with the same link takes it (its own design and controls, not
    the first page's); a page with another link is built whole. When everyone has left, no
    explorer stays alive."""
    from app import sessions
    from app.explorer import Explorer
    from app.headless import served_explorer

    kappas = {}
    leave = threading.Event()

    def page(url, name):
        def joined(session):
            slider = next(m for m in session.document.models if type(m).__name__ == "Slider"
                          and m.start == 0.05 and m.end == 0.99)
            kappas[name] = slider.value

        _open_until(url, leave, joined)
        assert _wait_for(lambda: name in kappas), f"page {name} did not join"

    earlier = weakref.WeakSet(Explorer.live)  # other tests' pages: not this test's to count
    with served_explorer(spare=True) as url:
        before = spare.counts()
        page(url, "first")
        assert _wait_for(lambda: spare.counts()["ready"]), "no spare after the first page"
        page(url, "second")
        assert spare.counts()["taken"] == before["taken"] + 1, "the second page took it"
        assert kappas["second"] == kappas["first"] == pytest.approx(0.7)
        assert _wait_for(lambda: spare.counts()["ready"]), "and the next one is built"
        taken = spare.counts()["taken"]
        with urllib.request.urlopen(url + "/?kappa=0.5", timeout=60) as r:
            assert r.status == 200  # another link: built whole
        assert spare.counts()["taken"] == taken
        leave.set()
        assert _wait_for(lambda: sessions.open_sessions() == 0, 60)
        assert _wait_for(lambda: not spare.counts()["ready"] and not spare.counts()["building"])
        # At most the page of the server's last request lingers (Tornado keeps a reference
        # to it until the next request; tests/test_sessions.py): the linked page, κ = 0.5.
        # Neither spare nor any page of the default link may stay.
        alive = lambda: [e.state.design.kappa for e in list(Explorer.live)  # noqa: E731
                         if e not in earlier]
        assert _wait_for(lambda: (gc.collect(), alive())[1] in ([], [0.5])), (
            f"explorers alive after everyone left, by κ: {alive()}")


@pytest.mark.browser
def test_a_page_from_the_spare_draws_and_answers_in_chromium(chromium):
    """A real browser's page made from the explorer built ahead is the whole page: drawn,
    and its κ key answered with the new peak."""
    from app.controls import label
    from app.headless import served_explorer, wait_for_render
    from vibring_core import Design, compute_spectra

    leave = threading.Event()
    with served_explorer(spare=True) as url:
        _open_until(url, leave)
        assert _wait_for(lambda: spare.counts()["ready"]), "no spare after the first page"
        taken = spare.counts()["taken"]
        page = chromium.new_page(viewport={"width": 1600, "height": 1000})
        page.goto(url + "/")
        wait_for_render(page)
        assert spare.counts()["taken"] == taken + 1, "the browser's page took the spare"
        page.get_by_role("slider", name=label(Design.param["kappa"]), exact=True).focus()
        page.keyboard.press("ArrowRight")
        expected = compute_spectra(Design(kappa=0.71)).summary.peak_ft_db
        page.locator("#peak-ft", has_text=f"Peak FT: {expected:.2f} dB").wait_for(
            timeout=15_000)
        page.close()
        leave.set()


@pytest.mark.browser
def test_a_page_built_ahead_becomes_the_new_sessions_own(monkeypatch, caplog):
    """The page built ahead is handed to the next session with its link: it is that session's
    document (its context, not the stand-in it was built with), what Panel read from the
    stand-in's request is read again from the real one (here the host: the first page came
    through 127.0.0.1, the second through localhost), it is counted as a session once it is
    taken (not while it waited), a join while the next is being built waits and takes it,
    and one never taken is not counted as a closed session."""
    from panel.io.state import state as panel_state

    from app import internals, sessions
    from app.headless import served_explorer

    adopted = []
    adopt = internals.adopt_built_ahead

    def recording(application, doc, session_context):
        assert internals.is_built_ahead(doc)
        waited = sessions.open_sessions()
        adopt(application, doc, session_context)
        adopted.append((doc, session_context, waited, sessions.open_sessions()))

    monkeypatch.setattr(internals, "adopt_built_ahead", recording)
    caplog.set_level(logging.INFO, logger="vibring.sessions")
    builder = spare.page_builder

    def slow_builder(session_context):
        build = builder(session_context)
        return lambda query: (time.sleep(2.0), build(query))[1]

    monkeypatch.setattr(spare, "page_builder", slow_builder)
    leave = threading.Event()
    with served_explorer(spare=True) as url:
        closed_before = sessions.closed_sessions()
        joined = []
        _open_until(url, leave, joined.append)
        assert _wait_for(lambda: spare.counts()["ready"]), "no page built ahead"
        assert sessions.open_sessions() == 1, "a page waiting to be taken is not a session"
        _open_until(url.replace("127.0.0.1", "localhost"), leave, joined.append)
        assert _wait_for(lambda: len(joined) == 2 and adopted)
        doc, context, waited, counted = adopted[0]
        assert doc.session_context is context
        assert not context.id.startswith("vibring-built-ahead")
        assert not internals.is_built_ahead(doc)
        assert (waited, counted) == (1, 2), "counted once, when taken"
        assert [m for m in caplog.messages if m.startswith("session opened")] == [
            "session opened (1 open)", "session opened (2 open; its page built ahead)"]
        assert panel_state._locations[doc].hostname == "localhost"
        made = [m.split(": ", 1)[1] for m in caplog.messages if m.startswith("session made")]
        assert made == ["its page was built for it", "it took the page ready"]
        assert _wait_for(lambda: spare.counts()["building"]), "the next one is being built"
        taken = spare.counts()["taken"]
        _open_until(url, leave, joined.append)  # while it is (each build waits 2 s first)
        assert _wait_for(lambda: len(joined) == 3)
        assert spare.counts()["taken"] == taken + 1, "a join during the build waits, takes it"
        made = [m for m in caplog.messages if m.startswith("session made")][-1]
        assert re.fullmatch(r"session made in (\d\.\d\d) s: it took the page after "
                            r"(\d\.\d\d) s of its build", made), made
        leave.set()
        assert _wait_for(lambda: sessions.open_sessions() == 0, 60)
        assert _wait_for(lambda: not spare.counts()["ready"] and not spare.counts()["building"])
        assert sessions.closed_sessions() - closed_before == 3, (
            "the page built ahead and never taken is not a closed session")


def _location(doc):
    return next(m for m in doc.models if type(m).__name__ == "Location")


def _text(serialized) -> str:
    """A serialized document (``Document.to_json()``) as text, with its binary buffers in
    place of their ids (new at each serialization)."""
    from bokeh.core.json_encoder import serialize_json

    text = serialize_json(serialized.content)
    for buffer in serialized.buffers:
        text = text.replace(str(buffer.id), buffer.to_base64())
    return text


@pytest.mark.browser
def test_a_page_built_ahead_is_sent_as_serialized_ahead_unless_it_changed(monkeypatch):
    """A page built ahead is serialized on the build thread: its session's pull sends that
    (Bokeh's own serialization is not run again), and the client has the server's page. A
    page changed after it was built (here its location: the join comes through another
    host) is serialized again at its pull, with the change."""
    from bokeh.protocol.messages.pull_doc_reply import pull_doc_reply

    from app import internals, sessions
    from app.headless import served_explorer

    made = []
    create = pull_doc_reply.create.__func__
    monkeypatch.setattr(pull_doc_reply, "create", classmethod(
        lambda cls, *args, **kwargs: made.append(1) or create(cls, *args, **kwargs)))
    adopted, sent = [], []
    adopt, take = internals.adopt_built_ahead, internals.take_serialized_ahead
    monkeypatch.setattr(internals, "adopt_built_ahead", lambda application, doc, context: (
        adopt(application, doc, context), adopted.append(doc)))

    def taking(doc):  # what is sent, and what Bokeh would send instead (under the same lock)
        serialized = take(doc)
        if serialized is not None:
            sent.append((_text(serialized), _text(doc.to_json())))
        return serialized

    monkeypatch.setattr(internals, "take_serialized_ahead", taking)
    leave = threading.Event()
    with served_explorer(spare=True) as url:
        joined = []
        _open_until(url, leave, joined.append)
        assert _wait_for(lambda: joined and spare.counts()["ready"]), "no page built ahead"
        assert len(made) == 1, "the first page is built and serialized at its join"
        _open_until(url, leave, joined.append)
        assert _wait_for(lambda: len(joined) == 2 and adopted)
        assert len(made) == 1 and len(sent) == 1, "the page was sent as serialized ahead"
        assert sent[0][0] == sent[0][1], "what was sent is not the page as it is"
        client, server = joined[1].document, adopted[0]
        assert {m.id for m in client.models} == {m.id for m in server.models}
        assert _wait_for(lambda: spare.counts()["ready"]), "no next page built ahead"
        _open_until(url.replace("127.0.0.1", "localhost"), leave, joined.append)
        assert _wait_for(lambda: len(joined) == 3 and len(adopted) == 2)
        assert len(made) == 2 and len(sent) == 1, "a page changed since its build is " \
            "serialized again"
        assert _location(joined[2].document).hostname == "localhost"
        assert _location(joined[1].document).hostname == "127.0.0.1"
        leave.set()
        assert _wait_for(lambda: sessions.open_sessions() == 0, 60)
