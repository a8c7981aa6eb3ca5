"""Sessions come and go without leaking: a closed session's explorer is freed."""

import contextlib
import gc
import time
import urllib.request

import pytest

from app.ui.explorer import Explorer

pytestmark = [pytest.mark.browser, pytest.mark.server]


def _live() -> int:
    return len(Explorer.live)


@pytest.fixture
def quick_expiry_server():
    """The explorer's server with sessions that expire 8 s after they go unused (long enough
    for a page on a loaded machine to open its websocket, short enough for a quick test:
    3 s expired a page before it connected when the CI shared the machine)."""
    from app.headless import served_explorer

    with served_explorer(unused_session_lifetime_milliseconds=8000,
                         check_unused_sessions_milliseconds=250) as url:
        yield url


def _wait_for(predicate, timeout=30.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        gc.collect()
        if predicate():
            return True
        time.sleep(0.2)
    return False


def test_page_views_without_a_websocket_leave_no_explorer_behind(quick_expiry_server):
    """Plain GETs build a session each (the explorer included); once they expire, every
    one of them is freed (they once stayed forever: ~4-6 MB a page view)."""
    from app.ui.explorer import Explorer

    before = _live()
    for views in (3, 6):  # the count must not grow with the number of page views
        built = Explorer.built
        for _ in range(views):
            with urllib.request.urlopen(quick_expiry_server + "/", timeout=30) as r:
                assert r.status == 200
        assert Explorer.built - built == views, "each page view builds an explorer"
        # At most the latest session's explorer lingers (the server keeps a reference to its
        # last request's session until the next one); before the fix all of them stayed.
        assert _wait_for(lambda: _live() <= before + 1), (
            f"{_live() - before} explorers left after {views} page views")


def test_browser_sessions_closed_are_freed(chromium, quick_expiry_server):
    from app.headless import wait_for_render

    before = _live()
    context = chromium.new_context()
    for _ in range(3):
        page = context.new_page()
        page.goto(quick_expiry_server + "/")
        wait_for_render(page)
        page.close()
    context.close()
    assert _wait_for(lambda: _live() <= before), f"{_live() - before} explorers leaked"


def test_a_page_attaches_with_the_model_graph_walked_once(monkeypatch):
    """Building a session's document: Bokeh walks its models once, not once per root and
    jslink added (16 walks when the sliders had jslinks, ~45 % of a page build; 7 now)."""
    import logging

    from bokeh.document import Document
    from bokeh.document.models import DocumentModelManager
    from panel.io.state import set_curdoc

    from app.ui.page import attach, create_app

    walks = []
    recompute = DocumentModelManager.recompute
    monkeypatch.setattr(DocumentModelManager, "recompute",
                        lambda self: (walks.append(1), recompute(self))[1])
    logging.getLogger("panel").disabled = True
    try:
        for frozen in (True, False):
            doc = Document()
            with set_curdoc(doc):
                template = create_app()
                walks.clear()
                if frozen:
                    attach(template, doc)
                else:  # the page as Panel attaches it by itself
                    template.server_doc(doc)
            assert len(doc.models) > 300  # the whole page (no session: all of it at once)
            if frozen:
                assert len(walks) == 1, walks
            else:
                assert len(walks) > 3, walks
    finally:
        logging.getLogger("panel").disabled = False


def test_a_named_trace_is_drawn_with_the_model_graph_walked_once(monkeypatch):
    """Issue 28 #15: a renderer added to a plot of a live page (a named design's trace on
    each of the five) made Bokeh walk all the page's models again for each new model and
    property (the first tolerance band did so: 8 walks, 0.63 s on the session's thread);
    frozen, it walks them once."""
    from bokeh.document import Document
    from bokeh.document.models import DocumentModelManager

    from app.ui import figures
    from app.ui.explorer import Explorer
    from app.ui.plot_view import NAMED

    walks = []
    recompute = DocumentModelManager.recompute
    monkeypatch.setattr(DocumentModelManager, "recompute",
                        lambda self: (walks.append(1), recompute(self))[1])
    for freeze, name in ((True, NAMED[0]), (False, NAMED[1])):  # 2 walks against 5 here
        explorer = Explorer(query={"capacitance": [b"1.6e-06"]})
        doc = Document()
        doc.add_root(explorer.plots.__panel__().get_root(doc))
        if not freeze:
            monkeypatch.setattr(figures, "frozen", lambda model: contextlib.nullcontext())
            import app.ui.plot_view
            import app.ui.plots
            for module in (app.ui.plots, app.ui.plot_view):
                monkeypatch.setattr(module, "frozen", lambda model: contextlib.nullcontext())
        view = explorer.plots.views["ft"]
        walks.clear()
        view.show_overlays([name])  # built on first use (frozen), then attached: one walk
        trace = view.overlay_renderers[name]
        assert trace.document is doc and trace.visible
        if freeze:
            assert len(walks) <= 2, walks
        else:
            assert len(walks) > 3, walks


def test_the_tolerance_band_adds_no_model_and_leaves_the_renderers_alone(monkeypatch):
    """Issue 28 #15: a band is built hidden with its plot and shown by ``visible``: adding a
    renderer to a live figure made BokehJS lay the whole page out again (~240 ms of the
    first band's ~520 ms in the browser, profiled), and Bokeh walk its models."""
    from bokeh.document import Document

    from app.ui.explorer import Explorer
    from app.ui.series import BANDED
    from vibring_core import tolerance

    explorer = Explorer(query={"capacitance": [b"1.6e-06"]})
    doc = Document()
    doc.add_root(explorer.plots.__panel__().get_root(doc))
    before = {m.id for m in doc.models}
    renderers = {k: list(v.figure.renderers) for k, v in explorer.plots.views.items()}
    result = tolerance(explorer.state.design, {"capacitance": ("normal", 0.05)}, n=32)
    explorer.plots.set_bands(result)
    assert {m.id for m in doc.models} == before
    assert {k: list(v.figure.renderers) for k, v in explorer.plots.views.items()} == renderers
    assert [k for k, v in explorer.plots.views.items() if v.band_shown] == list(BANDED)
    explorer.plots.set_bands(None)
    assert not any(v.band_shown for v in explorer.plots.views.values())
    assert {k: list(v.figure.renderers) for k, v in explorer.plots.views.items()} == renderers