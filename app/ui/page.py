"""One session's page: the explorer in its template (:func:`create_app`), attached to the
session's document (:func:`attach`).

Run with ``vibring serve``, or ``panel serve app/ui/page.py`` (Panel's own server, at ``/page``).
"""

from __future__ import annotations

import logging

import panel as pn

from vibring_core.design import Design
from app.patches import bokehjs
from app.ui import theme
from app.ui.controls import description, label
from app.ui.explorer import Explorer
from app.ui.lost_server import install_lost_server_notice
from app.ui.named import MAX_FILE_BYTES as NAMED_MAX_FILE_BYTES
from app.ui.named_card import NAMED_FILE_LABEL
from app.ui.upload_guard import install_upload_guard

TITLE = "vibring · vibration-ring design explorer"
log = logging.getLogger("vibring.explorer")


def create_app() -> pn.template.BaseTemplate:
    """One session's page: the template with the explorer, state from the URL query."""
    # The page font is global; the explorer's own classes are given only to the panes that
    # use them (raw_css would be copied into the shadow root of every one of ~200 components,
    # and the browser matches it in each on every style pass). No browser info (time zone,
    # dark mode, WebGL) is asked for: nothing uses it, and its probe of WebGL took 39 ms of
    # the browser's first-page build (docs/performance.md).
    pn.extension(global_css=[theme.PAGE_CSS], notifications=False, browser_info=False)
    query = dict(pn.state.session_args) if pn.state.curdoc is not None else {}
    bokehjs.install_stylesheet_fix(pn.state.curdoc)
    inputs = Design.input_parameters().values()
    bokehjs.install_accessibility(  # (the sliders name themselves: app.ui.slider)
        pn.state.curdoc, helps={label(p): description(p) for p in inputs},
        file_label=NAMED_FILE_LABEL)
    install_upload_guard(pn.state.curdoc, NAMED_MAX_FILE_BYTES, "named-designs file")
    install_lost_server_notice(pn.state.curdoc)
    doc = pn.state.curdoc
    live = doc is not None and doc.session_context is not None
    explorer = build_explorer(query, defer=live)

    # Bootstrap: no web fonts to fetch (the Fast and Vanilla designs load Google fonts). The
    # sidebar is one root, not one per item: each root makes Bokeh walk the whole model graph
    # again, and 22 roots cost ~0.3 s more per session than 7.
    template = pn.template.BootstrapTemplate(
        title=TITLE, sidebar=[pn.Column(*explorer.sidebar(), sizing_mode="stretch_width",
                                        margin=0)],
        main=explorer.main(), sidebar_width=330,
        meta_viewport="width=device-width, initial-scale=1",
        header_background=theme.BLUE, busy_indicator=None)
    template.explorer = explorer  # for tests and snapshots
    # What is below the fold follows the first paint, which the page reports (it would
    # compete with it in the browser; sent at Panel's onload, it came before the paint in 7
    # of 8 pages here); at once where there is no session.
    if not live:
        explorer.show_rest()
    else:
        explorer.viewport.param.watch(lambda event: explorer.show_rest(), "painted")
    return template


def attach(template, doc) -> None:
    """Attach ``template`` to ``doc`` (Panel's public ``server_doc``) with Bokeh's model graph
    frozen (``Document.models.freeze``): each root the template adds otherwise makes Bokeh
    walk all the page's models again (7 walks; 0.30-0.45 → 0.24 s of a build here; 16 walks
    and 1.4 → 0.8 s when the sliders had jslinks)."""
    with doc.models.freeze():
        template.server_doc(doc, title=TITLE)


def build_explorer(query: dict | None = None, defer: bool = False) -> Explorer:
    """The explorer of a link's ``query``; the default design if the link breaks it
    (``defer``: :class:`Explorer`'s)."""
    try:
        return Explorer(query=query, defer=defer)
    except Exception:  # never a traceback in the page: the default design, and why
        log.exception("the link %r could not be applied; serving the default design", query)
        explorer = Explorer(defer=defer)
        first = next(iter(explorer.controls.widgets))
        explorer.state.errors = {first: "The link could not be applied; showing the default "
                                        "design."}
        explorer.controls.show_errors(explorer.state.errors)
        return explorer


if pn.state.served:  # `panel serve app/ui/page.py`: Panel's own server, without vibring's
    _template = create_app()  # runtime (app.serve.server wires the sessions for `vibring serve`)
    _template.servable(title=TITLE)
