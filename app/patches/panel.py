"""Panel workarounds (1, 2, 4, 9, 11, 15, 17 of docs/patches.md): each one function
with its check; guarded by :mod:`.guard`."""

from __future__ import annotations

import html
import inspect

import panel as pn
from panel.reactive import Syncable
from .guard import InternalChanged, enabled

# -- 1. Panel: no debounce of browser changes (``Syncable._debounce``) ---------------------------
#: Panel waits this long after a browser change before running its Python callback
#: (``Syncable._debounce``, 50 ms by default) so that bursts coalesce. The explorer's whole
#: server-side update takes ~5 ms, so its controls answer at once; changes that arrive while
#: one is being handled still coalesce (Panel keeps the latest value of each property).
DEBOUNCE_MS = 0


def check_debounce() -> None:
    """``Syncable._debounce`` is an integer number of milliseconds (Panel 1.9: 50)."""
    value = getattr(Syncable, "_debounce", None)
    if not isinstance(value, int) or isinstance(value, bool):
        raise InternalChanged(f"panel Syncable._debounce is {value!r}, expected an int [ms]")


def respond_immediately(widget) -> None:
    """Drop Panel's debounce of browser changes for ``widget`` and its parts."""
    if not enabled("panel", "respond_immediately"):
        return
    for part in widget.select(Syncable):
        part._debounce = DEBOUNCE_MS


def debounce_of(widget) -> list[int]:
    """The debounce [ms] of ``widget`` and each of its parts (for tests)."""
    return [part._debounce for part in widget.select(Syncable)]


# -- 2. Panel: an HTML pane that sends only its text (``HTML._update``) --------------------------
def check_html_update() -> None:
    """``pn.pane.HTML._update(self, ref, model)`` exists, and ``_process_param_change``."""
    update = getattr(pn.pane.HTML, "_update", None)
    if update is None or list(inspect.signature(update).parameters) != ["self", "ref", "model"]:
        raise InternalChanged("panel pane HTML._update(self, ref, model) is gone or changed")
    if not callable(getattr(pn.pane.HTML, "_process_param_change", None)):
        raise InternalChanged("panel pane HTML._process_param_change is gone")


# -- 4. Panel/Bokeh: over-long links get a clean 414 (``bokeh.server.urls.per_app_patterns``) ---
#: Longest request URI served [characters]. A real link is under 1 kB; a longer one is
#: refused with 414 before Panel parses it (Panel's query parsing turns a digit string longer
#: than Python's 4300-digit limit into an HTTP 500).
MAX_URI_CHARS = 16_384
#: Longest single query value served [characters]: no number needs more.
MAX_VALUE_CHARS = 512

TOO_LONG_PAGE = """<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>vibring: link too long</title></head><body style="font-family: sans-serif">
<h1>This link is too long</h1><p>{reason}. A vibring link holds a few short numbers;
<a href="/">open the explorer with the default design</a>.</p></body></html>"""


def _too_long(request) -> str | None:
    """Why ``request`` is refused, or ``None``."""
    if len(request.uri) > MAX_URI_CHARS:
        return f"It has {len(request.uri)} characters; the limit is {MAX_URI_CHARS}"
    for key, values in request.query_arguments.items():
        for value in values:
            if len(value) > MAX_VALUE_CHARS:
                return (f"A value of {html.escape(key[:40])} has {len(value)} characters; "
                        f"the limit is {MAX_VALUE_CHARS}")
    return None


def _doc_route_index(patterns) -> int:
    for i, (pattern, handler, *_) in enumerate(patterns):
        if pattern == r"/?":
            return i
    raise InternalChanged("bokeh per_app_patterns has no document route r'/?'")


def check_doc_route() -> None:
    """Panel 1.9 puts its document handler at ``r'/?'`` in Bokeh's ``per_app_patterns``."""
    from bokeh.server.urls import per_app_patterns
    from panel.io.server import DocHandler

    handler = per_app_patterns[_doc_route_index(per_app_patterns)][1]
    if not (isinstance(handler, type) and issubclass(handler, DocHandler)):
        raise InternalChanged(f"the document route is served by {handler!r}, not Panel's")


#: ``admit(request) -> None | (status, html)``: who may have a page built (set by
#: :func:`install_request_limits`; :func:`app.serve.sessions.admit`).
_admission = {"admit": None}


def install_request_limits(admit=None) -> None:
    """Serve the document route with a handler that refuses over-long links with 414 and,
    when ``admit`` refuses a request, answers its status and page instead of building a
    session (no-op on an untested Panel; installed once, ``admit`` replaced)."""
    _admission["admit"] = admit
    if not enabled("panel", "request limits"):
        return
    from bokeh.server.urls import per_app_patterns

    i = _doc_route_index(per_app_patterns)
    handler = per_app_patterns[i][1]
    if getattr(handler, "vibring_bounded", False):
        return

    class BoundedDocHandler(handler):
        vibring_bounded = True

        def prepare(self):
            reason = _too_long(self.request)
            if reason is not None:
                self.set_status(414)
                self.set_header("Content-Type", "text/html; charset=utf-8")
                self.finish(TOO_LONG_PAGE.format(reason=reason))
                return None
            admit = _admission["admit"]
            refused = admit(self.request) if admit is not None else None
            if refused is not None:
                status, page = refused
                self.set_status(status)
                self.set_header("Retry-After", "5")
                self.set_header("Content-Type", "text/html; charset=utf-8")
                self.finish(page)
                return None
            return super().prepare()

    per_app_patterns[i] = (per_app_patterns[i][0], BoundedDocHandler, *per_app_patterns[i][2:])


# -- 9. Panel: a property update looks up the design's stylesheets only when they changed ----
#: Every property a component sends (a slider's value, a pane's text) first resolved the
#: page design's whole stylesheet set (``Reactive._update_properties`` → ``Design.params``:
#: modifiers, file paths, cached ``ImportedStyleSheet`` models), ~4 % of a loaded server's
#: time, although only a change of ``stylesheets`` uses it. The lookup is skipped otherwise.
def install_lean_property_updates() -> bool:
    """Skip the design lookup of updates without ``stylesheets``; ``False`` where skipped (an
    untested version)."""
    if not enabled("panel", "lean property updates"):
        return False
    from panel.reactive import Reactive

    if getattr(Reactive._update_properties, "vibring_lean", False):
        return True
    full = Reactive._update_properties

    def _update_properties(self, *events, doc):
        if any(event.name == "stylesheets" for event in events):
            return full(self, *events, doc=doc)
        return self._process_param_change({event.name: event.new for event in events})

    _update_properties.vibring_lean = True
    _update_properties.vibring_original = full
    Reactive._update_properties = _update_properties
    return True


def check_property_updates() -> None:
    """``Reactive._update_properties`` still uses the design's params for ``stylesheets``
    only, and otherwise passes the events' new values to ``_process_param_change``."""
    from panel.reactive import Reactive

    method = Reactive._update_properties
    source = inspect.getsource(getattr(method, "vibring_original", method))
    expected = ("self._design.params(self, doc)", "changes = {event.name: event.new",
                "if 'stylesheets' in changes and 'stylesheets' in params:",
                "return self._process_param_change(changes)")
    missing = [text for text in expected if text not in source]
    # the lookup, the test for stylesheets in it and their use: no other use of the params
    if missing or source.count("params") != 4:
        raise InternalChanged("panel Reactive._update_properties no longer uses the design's "
                              f"params for stylesheets only (missing: {missing})")


# -- 11. Panel: a widget's description sent as a plain-text tooltip (``_process_param_change``) --
def check_text_descriptions() -> None:
    """Panel's widgets still make their description's tooltip in ``_process_param_change``
    (the only place a description becomes a model), from the ``description`` key."""
    from panel.widgets.base import Widget

    source = inspect.getsource(Widget._process_param_change)
    if ('"description" in params' not in source.replace("'", '"')
            or "Tooltip(" not in source):
        raise InternalChanged("panel Widget._process_param_change no longer turns the "
                              "description into a Tooltip")


# -- 15. Panel: no process-wide "busy" count for every browser change (``_busy__ignore``) ----
#: Panel counts each browser change in a process-wide busy list (``state._add_busy_event`` /
#: ``_remove_busy_event``: the list copied and filtered, every ``state`` parameter made
#: writable and back, twice each, and the ``busy`` watchers run) for its busy indicator. The
#: explorer's page has none (``busy_indicator=None``; its jobs say they are working by
#: themselves), and one process-wide flag cannot say which page is busy anyway: ~4 % of a
#: loaded server's time (py-spy). No change is counted busy instead.
class _EveryEvent(list):
    """``_busy__ignore`` that holds every event name."""

    def __contains__(self, name) -> bool:
        return True


def install_no_busy_count() -> bool:
    """Stop Panel counting browser changes as "busy"; ``False`` where skipped (an untested
    version)."""
    if not enabled("panel", "no busy count"):
        return False
    if not isinstance(Syncable.__dict__.get("_busy__ignore"), _EveryEvent):
        Syncable._busy__ignore = _EveryEvent()
    return True


def check_busy_count() -> None:
    """Tried on a throwaway slider in its own document, by what it does: a change of its model
    (as from the browser) reaches the widget and is counted busy in Panel's process-wide
    ``state.busy``, and with ``_busy__ignore`` holding every event name it is not."""
    from bokeh.document import Document
    from panel.io.state import set_curdoc, state

    widget = pn.widgets.FloatSlider(start=0, end=1, value=0.5)
    doc = Document()
    with set_curdoc(doc):
        model = widget.get_root(doc)
    seen: list = []
    watcher = state.param.watch(lambda event: seen.append(event.new), "busy")
    try:
        with set_curdoc(doc):
            widget._busy__ignore = []  # Panel's own (this workaround may be installed)
            model.value = 0.25
            counted = list(seen)
            widget._busy__ignore = _EveryEvent()
            seen.clear()
            model.value = 0.75
    finally:
        state.param.unwatch(watcher)
    if widget.value != 0.75 or counted != [True, False] or seen:
        raise InternalChanged("panel no longer counts a browser change busy unless its name "
                              f"is in _busy__ignore (busy went {counted}, then {seen})")


# -- 17. Panel: MathJax only for an HTML pane that may typeset (``_panel_use_mathjax``) -------
#: Panel's page asks for BokehJS's MathJax bundle (1.7 MB of script to fetch, parse and run)
#: when the document holds any Panel HTML model at all ("may need MathJax"), even one with
#: ``disable_math`` set, although Bokeh's own test for its Div asks for it only where math is
#: on. Every HTML pane of the explorer sets ``disable_math`` (:class:`app.ui.widgets.HTML`:
#: a user's text is never typeset); with this, Panel asks for MathJax only where a pane leaves
#: math on. Measured (``benchmarks/first_paint.py --compare``, 10 pages each, interleaved):
#: a first page 5.08 → 3.37 MB fetched, painted 1.15 → 1.09 s, headline 1.89 → 1.71 s.
def _needs_mathjax(roots) -> bool:
    """Whether any HTML model of the page (the roots and every model they refer to; Panel
    looks at the roots only) has math on."""
    from panel.models.markup import HTML as PanelHTML

    return any(isinstance(m, PanelHTML) and not m.disable_math
               for root in roots for m in root.references())


def install_mathjax_if_used() -> bool:
    """Panel asks for MathJax only where an HTML model has math on; ``False`` where skipped
    (an untested version)."""
    if not enabled("panel", "MathJax if used"):
        return False
    import panel.io.resources as resources

    resources._panel_use_mathjax = _needs_mathjax
    return True


def check_mathjax_choice() -> None:
    """Panel's page resources still ask ``_panel_use_mathjax(roots)`` whether any HTML model
    may need MathJax: on a document of one math-on HTML model and one math-off one, the
    bundle has MathJax, and without the first it has not (this workaround installed)."""
    import panel.io.resources as resources
    from bokeh.document import Document
    from bokeh.resources import Resources
    from panel.models.markup import HTML as PanelHTML

    if not callable(getattr(resources, "_panel_use_mathjax", None)):
        raise InternalChanged("panel.io.resources._panel_use_mathjax(roots) is gone")
    saved = resources._panel_use_mathjax
    resources._panel_use_mathjax = _needs_mathjax
    try:
        got = []
        for maths in ((True, False), (True,)):
            doc = Document()
            for off in maths:
                doc.add_root(PanelHTML(text="x", disable_math=off))
            bundle = resources.bundle_resources(doc.roots, Resources(mode="server"))
            got.append(any("mathjax" in str(f) for f in bundle.js_files))
    finally:
        resources._panel_use_mathjax = saved
    if got != [True, False]:
        raise InternalChanged("panel's page resources no longer ask _panel_use_mathjax "
                              f"whether MathJax is needed (MathJax in the bundles: {got})")
