"""Every use of a private Panel or BokehJS internal, quarantined here (nowhere else).

Each workaround buys measured time on the slider's update path (README, Performance) and
relies on something the libraries do not promise. Each has:

* a **version guard**: it is applied only on the versions it was tested on
  (:data:`TESTED`, the same ranges as ``pyproject.toml``'s upper bounds and the lock file);
  elsewhere it is skipped with one logged warning, and the explorer still works, only slower;
* a **check** (:func:`check_all`) that inspects the internal it relies on and raises
  :class:`InternalChanged` if it is not as expected; ``tests/test_internals.py`` runs it, so
  a library upgrade that changes the internal fails the suite loudly instead of silently
  dropping the speed-up.
"""

from __future__ import annotations

import contextvars
import functools
import html
import inspect
import itertools
import logging
import threading
import time
import types
import weakref

import bokeh
import panel as pn
from bokeh.document import Document
from bokeh.models import CustomJS
from panel.reactive import Syncable

log = logging.getLogger("vibring.internals")
#: How long each new session took to make (16), with the sessions' own log lines.
made_log = logging.getLogger("vibring.sessions")

#: Versions each workaround was written and tested for: (lowest, first excluded) of
#: ``major.minor``.
TESTED = {"panel": ((1, 9), (1, 10)), "bokeh": ((3, 9), (3, 10))}


class InternalChanged(RuntimeError):
    """A private API a workaround relies on is not what it was tested against."""


def parse_version(text: str) -> tuple[int, int]:
    major, minor = text.split(".")[:2]
    return int(major), int("".join(ch for ch in minor if ch.isdigit()) or 0)


def tested(package: str) -> bool:
    """Whether the installed ``package`` (panel or bokeh) is a version the workarounds were
    tested on."""
    return _in_range(package, pn.__version__ if package == "panel" else bokeh.__version__)


@functools.lru_cache(maxsize=None)
def _in_range(package: str, version: str) -> bool:
    # Cached: LiveHTML asks on every slider move.
    low, high = TESTED[package]
    return low <= parse_version(version) < high


_warned: set[str] = set()


def reset_warnings() -> None:
    """Forget which skipped workarounds were already logged (each is logged once)."""
    _warned.clear()


def _enabled(package: str, what: str) -> bool:
    if tested(package):
        return True
    if what not in _warned:
        _warned.add(what)
        log.warning("%s skipped: %s %s is outside the tested range %s", what, package,
                    pn.__version__ if package == "panel" else bokeh.__version__,
                    TESTED[package])
    return False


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
    if not _enabled("panel", "respond_immediately"):
        return
    for part in widget.select(pn.widgets.Widget):
        part._debounce = DEBOUNCE_MS


def debounce_of(widget) -> list[int]:
    """The debounce [ms] of ``widget`` and each of its parts (for tests)."""
    return [part._debounce for part in widget.select(pn.widgets.Widget)]


# -- 1c. Panel: a browser change answered in one message (``Syncable._change_event``) ----------
#: Panel runs a browser change's Python callbacks (``_change_event``) without holding the
#: document: the explorer's update goes out as one message, then the editable slider's own
#: echo (its value box) as another. Each message costs Bokeh a pass over all of the
#: document's ~600 models (its references), so a control's whole answer is held and sent
#: as one.
def check_change_event() -> None:
    """``_change_coroutine`` still calls ``self._change_event(doc)`` (looked up on the
    instance, so a widget's own wins)."""
    source = inspect.getsource(Syncable._change_coroutine)
    if "self._change_event(doc)" not in source:
        raise InternalChanged("panel Syncable._change_coroutine no longer calls "
                              "self._change_event(doc)")


def answer_in_one_message(widget) -> None:
    """Hold the document while ``widget`` (and each of its parts) handles a browser change,
    so that everything it changes goes out in one message."""
    if not _enabled("panel", "answer_in_one_message"):
        return
    from panel.io.document import hold

    for part in widget.select(pn.widgets.Widget):
        change_event = part._change_event

        def held(doc, change_event=change_event):
            with hold(doc):
                change_event(doc)

        part._change_event = held


# -- 1b. Panel: the editable slider's value box (``EditableFloatSlider._value_edit``) -------------
#: Width [px] of the typed-value box beside a slider's label (Panel: a quarter of the widget's
#: width, 68 px here, where "0.0020" ran under the spinner's arrows), and room kept for them.
VALUE_BOX_PX = 84
VALUE_BOX_CSS = (":host(.slider-edit) .bk-input-group .bk-input { padding-right: 16px; }")


def check_value_box() -> None:
    """``EditableFloatSlider`` builds its value box as ``_value_edit`` (a widget with
    ``width`` and ``stylesheets``)."""
    w = pn.widgets.EditableFloatSlider(start=0, end=1, value=0.5)
    box = getattr(w, "_value_edit", None)
    if not isinstance(box, pn.widgets.Widget) or "stylesheets" not in box.param:
        raise InternalChanged("panel EditableFloatSlider._value_edit is gone or changed")


def widen_value_box(widget) -> None:
    """Give an editable slider's value box room for its digits beside the spinner arrows."""
    if not _enabled("panel", "widen_value_box"):
        return
    box = widget._value_edit
    box.param.update(width=VALUE_BOX_PX, stylesheets=[*box.stylesheets, VALUE_BOX_CSS])


# -- 2. Panel: an HTML pane that sends only its text (``HTML._update``) --------------------------
def check_html_update() -> None:
    """``pn.pane.HTML._update(self, ref, model)`` exists, and ``_process_param_change``."""
    update = getattr(pn.pane.HTML, "_update", None)
    if update is None or list(inspect.signature(update).parameters) != ["self", "ref", "model"]:
        raise InternalChanged("panel pane HTML._update(self, ref, model) is gone or changed")
    if not callable(getattr(pn.pane.HTML, "_process_param_change", None)):
        raise InternalChanged("panel pane HTML._process_param_change is gone")


class LiveHTML(pn.pane.HTML):
    """An HTML pane for text that changes on every slider move.

    A change of ``object`` makes :class:`panel.pane.HTML` recompute every property of its model
    (the design's stylesheets included) before sending the one that changed: ~0.8 ms a pane,
    most of the server-side update. This pane sends only the new text; everything else about
    it is Panel's HTML pane (and on an untested Panel it is exactly Panel's HTML pane).
    """

    def _update(self, ref, model) -> None:
        if not _enabled("panel", "LiveHTML"):
            return super()._update(ref, model)
        model.update(**self._process_param_change({"object": self.object}))


# -- 3. BokehJS: skip unchanged stylesheet writes (``InlineStyleSheet._update``) -----------------
#: Marker set on the patched prototype (tests look for it).
MARKER = "__vibring_skip_unchanged__"

#: Every renderer of a Bokeh plot (glyphs, axes, grids, title) rewrites its ``position``
#: stylesheet on every paint, with the same text when nothing moved (BokehJS 3.9
#: ``core/dom.ts``: ``InlineStyleSheet._update`` sets ``textContent`` unconditionally). Each
#: write makes Chromium re-resolve the styles of that plot's shadow root, and the next visual
#: property read forces it: ~35 ms of main-thread work per slider step for five plots
#: (Chrome CPU profile, README). Skipping writes of unchanged text keeps exactly the text the
#: stylesheet would have had. If the internal is missing, the page says so in the console.
SKIP_UNCHANGED_STYLESHEET_WRITES = f"""
const dom = (typeof Bokeh !== "undefined" && Bokeh.require) ? Bokeh.require("core/dom") : null
const proto = dom != null && dom.InlineStyleSheet != null ? dom.InlineStyleSheet.prototype : null
if (proto == null || typeof proto._update !== "function") {{
  console.warn("vibring: BokehJS InlineStyleSheet._update not found; stylesheet fix not applied")
}} else if (!proto.{MARKER}) {{
  const update = proto._update
  proto._update = function (css) {{
    if (this.el.textContent !== css) {{
      update.call(this, css)
    }}
  }}
  proto.{MARKER} = true
}}
"""


def install_stylesheet_fix(doc: Document | None) -> None:
    """Run the BokehJS fix in the browser once ``doc`` is ready (no-op without a document or
    on an untested Bokeh)."""
    if doc is None or not _enabled("bokeh", "stylesheet fix"):
        return
    doc.js_on_event("document_ready", CustomJS(code=SKIP_UNCHANGED_STYLESHEET_WRITES))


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
#: :func:`install_request_limits`; :func:`app.sessions.admit`).
_admission = {"admit": None}


def install_request_limits(admit=None) -> None:
    """Serve the document route with a handler that refuses over-long links with 414 and,
    when ``admit`` refuses a request, answers its status and page instead of building a
    session (no-op on an untested Panel; installed once, ``admit`` replaced)."""
    _admission["admit"] = admit
    if not _enabled("panel", "request limits"):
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


# -- 5. Panel: a closed session's jslinks are released (``panel.links.Callback.registry``) --------
def check_link_registry() -> None:
    """``panel.links.Callback.registry`` is the weak-key dict of jslinks Panel 1.9 keeps."""
    import weakref

    from panel.links import Callback

    if not isinstance(getattr(Callback, "registry", None), weakref.WeakKeyDictionary):
        raise InternalChanged("panel.links.Callback.registry is gone or no longer weak-keyed")


def release_links(widgets) -> int:
    """Drop the jslinks of ``widgets`` (and their parts) from Panel's global registry; returns
    how many entries went.

    Panel's ``EditableFloatSlider`` links its parts in the browser with ``jslink``; the
    registry holds each link under its source widget *weakly*, but the link holds the source
    strongly, so the entry never goes, and with it every session's explorer stays alive
    (4-6 MB a page view, measured). Called when a session closes.
    """
    if not _enabled("panel", "release_links"):
        return 0
    from panel.links import Callback

    gone = 0
    for widget in widgets:
        for part in widget.select(pn.widgets.Widget):
            if Callback.registry.pop(part, None) is not None:
                gone += 1
    return gone


# -- 6. BokehJS: screen readers and keyboard (noUiSlider handles, spinners, "?" icons) --------
#: Marker set on each labelled handle (tests look for it).
LABELLED = "data-vibring-label"

ACCESSIBILITY = """
const labels = LABELS, helps = HELPS
let tries = 0
const sequence = () => {
  const seq = []
  const walk = (root) => {
    for (const el of root.querySelectorAll('*')) {
      seq.push(el)
      if (el.shadowRoot) walk(el.shadowRoot)
    }
  }
  walk(document)
  return seq
}
const has = (el, cls) => el.classList && el.classList.contains(cls)
// noUiSlider writes aria-valuenow/min/max rounded to one decimal (x/a reads 0.0 / 0.0 / 0.0):
// rewrite them with the slider's own numbers whenever it writes them.
const precise = (handle) => {
  const target = handle.closest('.noUi-target')
  const api = target && target.noUiSlider
  if (!api) return
  const write = () => {
    const r = api.options.range
    const values = {'aria-valuenow': api.get(true), 'aria-valuemin': r.min, 'aria-valuemax': r.max}
    for (const [k, v] of Object.entries(values)) {
      // 12 significant digits: a step's float sum (0.7000000000000001) reads as 0.7.
      const text = String(Number(Number(Array.isArray(v) ? v[0] : v).toPrecision(12)))
      if (handle.getAttribute(k) !== text) handle.setAttribute(k, text)
    }
  }
  new MutationObserver(write).observe(handle, {attributes: true,
                                               attributeFilter: ['aria-valuenow']})
  write()
}
// The "?" help shows on keyboard focus of its control, not only on mouse hover, and its text
// is the control's accessible description.
const helpOnFocus = (icon, targets, help) => {
  icon.setAttribute('aria-hidden', 'true')
  for (const t of targets) {
    if (help) t.setAttribute('aria-description', help)
    t.addEventListener('focus', () => icon.dispatchEvent(new Event('mouseenter')))
    t.addEventListener('blur', () => icon.dispatchEvent(new Event('mouseleave')))
  }
}
const fix = () => {
  const seq = sequence()
  const handles = seq.filter(el => has(el, 'noUi-handle'))
  if (handles.length < labels.length && tries++ < 100) { setTimeout(fix, 100); return }
  let k = 0, input = null, spins = [], slider = null
  for (const el of seq) {
    if (el.tagName === 'INPUT' && el.type === 'file') {
      el.setAttribute('aria-label', FILE_LABEL)
    } else if (el.tagName === 'INPUT' && has(el, 'bk-input')) {
      input = el; spins = []
      const root = el.getRootNode()
      const title = root.querySelector && root.querySelector('label')
      const name = title ? title.textContent.trim().replace(/:$/, '') : ''
      const icon = root.querySelector && root.querySelector('.bk-description')
      if (name && icon) { helpOnFocus(icon, [el], helps[name]); slider = null }
    } else if (has(el, 'bk-spin-btn')) {
      spins.push(el)
    } else if (has(el, 'noUi-handle') && k < labels.length) {
      const name = labels[k++]
      el.setAttribute('aria-label', name)
      el.setAttribute('MARKER', '1')
      precise(el)
      // One tab stop for the value box and one for the handle: the spinner's arrow buttons
      // repeat what the arrow keys do in the box.
      for (const b of spins) { b.tabIndex = -1; b.setAttribute('aria-hidden', 'true') }
      if (input) input.setAttribute('aria-label', name)
      slider = {name, targets: input ? [input, el] : [el]}
    } else if (has(el, 'bk-description') && slider) {
      helpOnFocus(el, slider.targets, helps[slider.name])
      slider = null
    }
  }
}
fix()
""".replace("MARKER", LABELLED)


def install_accessibility(doc: Document | None, sliders: list[str], helps: dict[str, str],
                          file_label: str) -> None:
    """Screen-reader names and keyboard help for Bokeh's widgets, run once the page is drawn:

    - each slider handle (noUiSlider, ``role=slider`` without a name) and its value box get the
      control's name (``sliders``, in the order of the sliders on the page);
    - ``aria-valuenow/min/max`` carry the slider's numbers in full, not rounded to 0.1;
    - the spinners' arrow buttons leave the tab order (the arrow keys step the box);
    - each "?" help (``helps``: control name → text) becomes the control's accessible
      description and shows while the control has keyboard focus;
    - the file chooser gets ``file_label``.
    """
    if doc is None or not _enabled("bokeh", "accessibility"):
        return
    import json

    code = (ACCESSIBILITY.replace("LABELS", json.dumps(sliders))
            .replace("HELPS", json.dumps(helps)).replace("FILE_LABEL", json.dumps(file_label)))
    doc.js_on_event("document_ready", CustomJS(code=code))


def check_all() -> None:
    """Raise :class:`InternalChanged` unless every internal used here is as tested (the
    BokehJS one is checked in the browser by the tests)."""
    for package in TESTED:
        if not tested(package):
            raise InternalChanged(f"{package} is outside the tested range {TESTED[package]}")
    check_debounce()
    check_change_event()
    check_value_box()
    check_html_update()
    check_doc_route()
    check_link_registry()
    check_session_build()
    check_pull_reply()
    check_property_updates()
    check_class_defaults()
    check_text_descriptions()
    check_open_sessions()
    check_curdoc_stack()
    check_patch_serializer()
    check_busy_count()
    check_pages_built_ahead()


# -- 7. Panel/Bokeh: a session's document built off the server's thread (``create_session_if_needed``)
#: Bokeh builds a new session's document (the explorer's ~600 models, ~1 s) on the server's
#: one thread, in ``ApplicationContext.create_session_if_needed``, so every open session's
#: updates wait behind each join. That coroutine awaits ``on_session_created`` just before
#: the synchronous ``initialize_document``: the build is moved into that await, on a worker
#: thread (``BUILD_THREADS``), and ``initialize_document`` then finds the document built.
#: The build still takes the GIL, but Python hands it back every few ms, so the server's
#: thread keeps answering the other sessions while a page is built.
BUILD_THREADS = 1


def install_session_build_thread() -> bool:
    """Build each new session's document on a worker thread (Panel's ``Application``, so
    threaded and forked servers alike); ``False`` where skipped (an untested version)."""
    if not (_enabled("bokeh", "session build thread")
            and _enabled("panel", "session build thread")):
        return False
    import asyncio
    import threading
    import weakref
    from concurrent.futures import ThreadPoolExecutor

    from panel.io.application import Application
    from panel.io.state import state as panel_state

    if getattr(Application, "vibring_threaded_build", False):
        return True
    pool = ThreadPoolExecutor(BUILD_THREADS, thread_name_prefix="vibring-build")
    initialize, created = Application.initialize_document, Application.on_session_created
    built = weakref.WeakSet()

    async def on_session_created(self, session_context):
        await created(self, session_context)
        doc = session_context._document
        if is_built_ahead(doc):  # a page built ahead (16): it is this session's now
            adopt_built_ahead(self, doc, session_context)
        else:
            from app.cards import built_under_lock

            await asyncio.get_running_loop().run_in_executor(pool, built_under_lock,
                                                             initialize, self, doc)
        built.add(doc)
        if doc in panel_state._thread_id_:  # Panel claimed it for the builder: now the
            panel_state._thread_id_[doc] = threading.get_ident()  # server thread's

    def initialize_document(self, doc):
        if doc in built:
            built.discard(doc)
            return
        initialize(self, doc)

    Application.on_session_created = on_session_created
    Application.initialize_document = initialize_document
    Application.vibring_threaded_build = True
    Application.vibring_initialize = initialize
    Application.vibring_build_pool = pool
    return True


def build_pool():
    """The thread that builds sessions' documents (:func:`install_session_build_thread`), or
    ``None`` where pages are built on the server's thread."""
    from panel.io.application import Application

    return getattr(Application, "vibring_build_pool", None)


def check_session_build() -> None:
    """``create_session_if_needed`` still awaits ``on_session_created`` before it calls
    ``initialize_document`` on the same document, and the session context keeps it."""
    from bokeh.server.contexts import ApplicationContext, BokehSessionContext

    create = ApplicationContext.create_session_if_needed
    source = inspect.getsource(getattr(create, "vibring_original", create))  # (16 wraps it)
    hook = source.find("await self._application.on_session_created(session_context)")
    build = source.find("self._application.initialize_document(doc)")
    if not 0 <= hook < build:
        raise InternalChanged("ApplicationContext.create_session_if_needed no longer awaits "
                              "on_session_created before initialize_document")
    if "self._document = document" not in inspect.getsource(BokehSessionContext.__init__):
        raise InternalChanged("BokehSessionContext no longer keeps its document as _document")
    from panel.io.state import state as panel_state

    if not hasattr(panel_state, "_thread_id_"):
        raise InternalChanged("panel.state no longer keeps each document's thread")


# -- 8. Bokeh: a new page's document serialized off the server's thread (``_handle_pull``) -------
#: A page's websocket first pulls its whole document (``PULL-DOC-REPLY``): Bokeh serializes the
#: explorer's ~600 models on the server's one thread, ~0.2 s during which no other session's
#: update is answered (a room's joins were its updates' slowest tail). The serialization runs
#: on a worker thread instead, still under that session's document lock (nothing of its own
#: runs meanwhile); the other sessions keep being answered while it runs. A page built ahead
#: (16) was serialized on the build thread already: unless it changed since, that is sent.
#: Callbacks registered with :func:`when_page_sent` run once the reply is made.
PULL_THREADS = 1


def install_pull_off_thread() -> bool:
    """Serialize each session's document for its page on a worker thread; ``False`` where
    skipped (an untested version)."""
    if not _enabled("bokeh", "pull reply thread"):
        return False
    import asyncio
    from concurrent.futures import ThreadPoolExecutor

    from bokeh.server import session as bokeh_session

    ServerSession = bokeh_session.ServerSession
    if pulls_through_here():
        return True
    pool = ThreadPoolExecutor(PULL_THREADS, thread_name_prefix="vibring-pull")
    body = ServerSession._handle_pull.__wrapped__  # the body, without the lock

    def reply(self, message, connection):
        serialized = take_serialized_ahead(self.document)  # (16: a page built ahead)
        if serialized is None:
            return body(self, message, connection)
        return pull_reply(message.header["msgid"], serialized)

    def handle_pull(self, message, connection):
        # An awaitable: the lock wrapper awaits it inside the session's critical section.
        made = asyncio.get_running_loop().run_in_executor(pool, reply, self, message,
                                                          connection)
        waiting = getattr(self.document, "vibring_when_sent", None)
        if waiting:
            self.document.vibring_when_sent = []
            made.add_done_callback(lambda _: [callback() for callback in waiting])
        return made

    locked = bokeh_session._needs_document_lock(handle_pull)
    locked.vibring_threaded_pull = True
    locked.vibring_original = body
    ServerSession._handle_pull = locked
    return True


def pull_reply(request_id, serialized):
    """Bokeh's ``PULL-DOC-REPLY`` to the request ``request_id`` with a document already
    serialized (``Document.to_json()``), as ``pull_doc_reply.create`` makes it."""
    from bokeh.protocol.messages.pull_doc_reply import PullDoc, pull_doc_reply

    msg = pull_doc_reply(pull_doc_reply.create_header(request_id=request_id), {},
                         PullDoc(doc=serialized.content))
    msg.add_buffers(*serialized.buffers)
    return msg


def pulls_through_here() -> bool:
    """Whether pages pull their documents through :func:`install_pull_off_thread` (not where
    it was skipped): only then are :func:`when_page_sent` callbacks run and a serialization
    ahead (16) sent."""
    from bokeh.server.session import ServerSession

    return getattr(ServerSession._handle_pull, "vibring_threaded_pull", False)


def when_page_sent(doc, callback) -> bool:
    """Call ``callback()`` on the server's loop once ``doc``'s page has been serialized for the
    first page that pulls it; ``False`` (never called) where pages are not pulled through this
    module (:func:`install_pull_off_thread` skipped)."""
    if not pulls_through_here():
        return False
    if getattr(doc, "vibring_when_sent", None) is None:
        doc.vibring_when_sent = []  # (on the document, not keyed by it: no leak)
    doc.vibring_when_sent.append(callback)
    return True


def check_pull_reply() -> None:
    """``ServerSession._handle_pull`` is still the document-locked body that builds the reply,
    and the lock wrapper still awaits an awaitable result inside its critical section."""
    from bokeh.server import session as bokeh_session

    handle = bokeh_session.ServerSession._handle_pull
    body = getattr(handle, "vibring_original", None) or getattr(handle, "__wrapped__", None)
    if body is None or "PULL-DOC-REPLY" not in inspect.getsource(body):
        raise InternalChanged("ServerSession._handle_pull no longer wraps the PULL-DOC-REPLY body")
    wrapper = inspect.getsource(bokeh_session._needs_document_lock)
    if "inspect.isawaitable(result)" not in wrapper or "await result" not in wrapper:
        raise InternalChanged("bokeh's _needs_document_lock no longer awaits an awaitable result")
    from bokeh.protocol.messages.pull_doc_reply import pull_doc_reply

    create = inspect.getsource(pull_doc_reply.create)
    made = ("serialized = document.to_json()", "content = PullDoc(doc=serialized.content)",
            "msg = cls(header, metadata, content)", "msg.add_buffers(*serialized.buffers)")
    if any(line not in create for line in made):
        raise InternalChanged("pull_doc_reply.create no longer makes its reply from "
                              "Document.to_json() as pull_reply does")


# -- 9. Panel: a property update looks up the design's stylesheets only when they changed ----
#: Every property a component sends (a slider's value, a pane's text) first resolved the
#: page design's whole stylesheet set (``Reactive._update_properties`` → ``Design.params``:
#: modifiers, file paths, cached ``ImportedStyleSheet`` models), ~4 % of a loaded server's
#: time, although only a change of ``stylesheets`` uses it. The lookup is skipped otherwise.
def install_lean_property_updates() -> bool:
    """Skip the design lookup of updates without ``stylesheets``; ``False`` where skipped (an
    untested version)."""
    if not _enabled("panel", "lean property updates"):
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


# -- 10. Bokeh: per-class facts of each model's properties computed once ------------------------
#: Every property default Bokeh looks up (~110 000 a page build) merged the overridden
#: defaults of the model's whole class hierarchy into a new dict
#: (``HasProps._overridden_defaults``), and every model built asked each of its properties
#: whether its default must be made anew (``PropertyDescriptor.has_unstable_default``: the
#: property's type tree walked again), although both are fixed once the class exists. Both
#: are kept per class instead: a page's build and first serialization 1.20 → 1.12 s with the
#: first, 1.19 → 1.05 s more with the second (medians of 12, interleaved, in one process).
def install_class_defaults_cache() -> bool:
    """Compute each class's overridden defaults, and each property's "unstable default" per
    class, once; ``False`` where skipped (an untested version)."""
    if not _enabled("bokeh", "class defaults cache"):
        return False
    from bokeh.core.has_props import HasProps
    from bokeh.core.property.descriptors import PropertyDescriptor

    current = HasProps.__dict__["_overridden_defaults"].__func__
    if getattr(current, "vibring_cached", False):
        return True
    cache: dict[type, dict] = {}

    def _overridden_defaults(cls) -> dict:
        try:
            return cache[cls]
        except KeyError:
            return cache.setdefault(cls, current(cls))

    unstable = PropertyDescriptor.has_unstable_default

    def has_unstable_default(self, obj) -> bool:
        known = self.__dict__.get("_vibring_unstable")
        if known is None:  # this descriptor's first model
            known = self.__dict__.setdefault("_vibring_unstable", {})
        cls = type(obj)
        try:
            return known[cls]
        except KeyError:
            return known.setdefault(cls, unstable(self, obj))

    for patched, original in ((_overridden_defaults, current),
                              (has_unstable_default, unstable)):
        patched.vibring_cached = True
        patched.vibring_original = original
    HasProps._overridden_defaults = classmethod(_overridden_defaults)
    PropertyDescriptor.has_unstable_default = has_unstable_default
    return True


def check_class_defaults() -> None:
    """``HasProps._overridden_defaults`` still depends on the class only (its MRO's
    ``__overridden_defaults__``), its one caller still copies what it reads, and
    ``has_unstable_default`` still depends on the property and the class's overrides only."""
    from bokeh.core.has_props import HasProps
    from bokeh.core.property.bases import Property
    from bokeh.core.property.descriptors import PropertyDescriptor

    method = HasProps.__dict__["_overridden_defaults"].__func__
    source = inspect.getsource(getattr(method, "vibring_original", method))
    body = source.split('"""')[-1].split("'''")[-1]
    if ("reversed(cls.__mro__)" not in body or "__overridden_defaults__" not in body
            or "self" in body):
        raise InternalChanged("bokeh HasProps._overridden_defaults no longer depends on the "
                              "class's MRO only")
    caller = inspect.getsource(Property.themed_default)
    if ("cls._overridden_defaults()" not in caller
            or "self._copy_default(overrides[name]" not in caller):
        raise InternalChanged("bokeh Property.themed_default no longer copies the overridden "
                              "default it reads")
    method = PropertyDescriptor.has_unstable_default
    code = inspect.getsource(getattr(method, "vibring_original", method))
    code = "\n".join(line for line in code.splitlines()[1:] if not line.strip().startswith("#"))
    if (code.count("obj") != 1 or "obj.__overridden_defaults__.get(self.name" not in code
            or "self.property._may_have_unstable_default()" not in code):
        raise InternalChanged("bokeh PropertyDescriptor.has_unstable_default no longer depends "
                              "on the property and its class's overrides only")
    if "callable(self._default)" not in inspect.getsource(Property._may_have_unstable_default):
        raise InternalChanged("bokeh Property._may_have_unstable_default no longer depends on "
                              "the property's default only")


# -- 11. Panel: a widget's description sent as a plain-text tooltip (``_process_param_change``) --
#: Panel renders every widget's ``description`` as Markdown into an HTML model under a Bokeh
#: ``Tooltip`` (``Widget._process_param_change``): a Markdown parse and one more model per
#: control on every join (27 of each a page), for help texts that are plain (a test keeps
#: every description so: its Markdown is its own text in a paragraph). The explorer's text
#: boxes and menus send the text itself as the tooltip's content, which BokehJS shows as a
#: text node, with Panel's own tooltip position and style.
TOOLTIP_CSS = ":host { white-space: initial; max-width: 300px; }"


def tooltip(text: str):
    """``text`` as a Bokeh tooltip, shown as plain text, styled as Panel's."""
    from bokeh.models import Tooltip

    return Tooltip(content=text, position="right", stylesheets=[TOOLTIP_CSS])


class _TextDescription:
    """A Panel widget whose ``description`` goes to the browser as a :func:`tooltip`
    (Panel's own Markdown tooltip on an untested version)."""

    def _process_param_change(self, params):
        if "description" not in params or not _enabled("panel", "plain-text descriptions"):
            return super()._process_param_change(params)
        text = params.pop("description")
        params = super()._process_param_change(params)
        params["description"] = tooltip(text) if text else None
        return params


class TextBox(_TextDescription, pn.widgets.TextInput):
    """A text input whose help is a plain-text tooltip."""


class Choice(_TextDescription, pn.widgets.Select):
    """A menu whose help is a plain-text tooltip."""


class TextArea(_TextDescription, pn.widgets.TextAreaInput):
    """A text area whose help is a plain-text tooltip."""


def check_text_descriptions() -> None:
    """Panel's widgets still make their description's tooltip in ``_process_param_change``
    (the only place a description becomes a model), from the ``description`` key."""
    from panel.widgets.base import Widget

    source = inspect.getsource(Widget._process_param_change)
    if ('"description" in params' not in source.replace("'", '"')
            or "Tooltip(" not in source):
        raise InternalChanged("panel Widget._process_param_change no longer turns the "
                              "description into a Tooltip")


# -- 12. Panel/Bokeh: the sessions a threaded test server still has (``state._servers``) -------
#: A stopped server does not close the sessions it still has, so the process's session count
#: (``app.sessions``) would stay up for the next server of a test run;
#: :func:`app.headless.served_explorer` counts them closed (:func:`app.headless.forget_sessions`).
def open_session_ids(thread) -> list[str]:
    """The ids of the sessions a threaded server (Panel's ``StoppableThread``) has now."""
    from panel.io.state import state as panel_state

    entry = panel_state._servers.get(getattr(thread, "server_id", None))
    if not entry:
        return []
    return [s.id for context in list(entry[0]._tornado._applications.values())
            for s in list(context.sessions)]


def check_open_sessions() -> None:
    """Panel still registers each server as ``(server, ...)`` by id, and Bokeh's server still
    keeps its application contexts, each with its sessions."""
    from bokeh.server.contexts import ApplicationContext
    from bokeh.server.server import BaseServer
    from bokeh.server.tornado import BokehTornado
    from panel.io.state import state as panel_state

    if not isinstance(getattr(panel_state, "_servers", None), dict):
        raise InternalChanged("panel.state no longer keeps its servers by id")
    if ("self._applications" not in inspect.getsource(BokehTornado.__init__)
            or "self._tornado = " not in inspect.getsource(BaseServer.__init__)
            or not isinstance(ApplicationContext.__dict__.get("sessions"), property)):
        raise InternalChanged("bokeh's server no longer keeps its application contexts' "
                              "sessions")


# -- 13. Bokeh: each thread its own current document (``bokeh.io.doc._PATCHED_CURDOCS``) ------
#: Bokeh keeps the document a callback runs for on one process-wide stack (``patch_curdoc``
#: pushes it, ``curdoc()`` reads the top), and Panel's ``state.curdoc`` falls back to it. With
#: pages built on the session-build thread (7) and the next page's explorer built ahead there
#: (:mod:`app.spare`), one thread saw the other's document: a spare built while another
#: session's callback ran on the server's thread took that session's document as its own
#: (its deferred work scheduled there, ``pn.io.hold`` holding it from the wrong thread), and a
#: callback whose entry the other thread had popped saw the page being built. Each thread
#: gets its own stack instead; within one thread nothing changes.
class _StackPerThread(threading.local):
    """A list-like stack, one per thread (all ``patch_curdoc`` and ``curdoc`` use of it)."""

    def __init__(self) -> None:
        self.items: list = []

    def append(self, item) -> None:
        self.items.append(item)

    def pop(self, index: int = -1):
        return self.items.pop(index)

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, index):
        return self.items[index]


def install_curdoc_per_thread() -> bool:
    """Give each thread its own Bokeh "current document" stack; ``False`` where skipped (an
    untested version)."""
    if not _enabled("bokeh", "current document per thread"):
        return False
    from bokeh.io import doc as bokeh_doc

    if not isinstance(bokeh_doc._PATCHED_CURDOCS, _StackPerThread):
        stack = _StackPerThread()
        for item in list(bokeh_doc._PATCHED_CURDOCS):  # this thread's, if any
            stack.append(item)
        bokeh_doc._PATCHED_CURDOCS = stack
    return True


def check_curdoc_stack() -> None:
    """``curdoc`` and ``patch_curdoc`` still use the module's ``_PATCHED_CURDOCS`` by name,
    only through ``len``, ``[-1]``, ``append`` and ``pop``."""
    from bokeh.io import doc as bokeh_doc

    uses = {"curdoc": ("len(_PATCHED_CURDOCS)", "_PATCHED_CURDOCS[-1]()"),
            "patch_curdoc": ("_PATCHED_CURDOCS.append(", "_PATCHED_CURDOCS.pop()")}
    for name, needed in uses.items():
        function = getattr(bokeh_doc, name)
        source = inspect.getsource(getattr(function, "__wrapped__", function))
        if any(text not in source for text in needed):
            raise InternalChanged(f"bokeh.io.doc.{name} no longer uses the module's "
                                  f"_PATCHED_CURDOCS stack as tested")
        if source.count("_PATCHED_CURDOCS") != len(needed) + ("global" in source):
            raise InternalChanged(f"bokeh.io.doc.{name} uses _PATCHED_CURDOCS otherwise")
    users = [m for m in _modules_naming("_PATCHED_CURDOCS") if m != bokeh_doc.__name__]
    if users:
        raise InternalChanged(f"{', '.join(users)} use bokeh's _PATCHED_CURDOCS directly")


def _modules_naming(name: str) -> list[str]:
    """The loaded bokeh and panel modules whose source names ``name``."""
    import sys

    out = []
    for module_name, module in list(sys.modules.items()):
        if not module_name.startswith(("bokeh.", "panel.")) or module is None:
            continue
        try:
            source = inspect.getsource(module)
        except (OSError, TypeError):
            continue
        if name in source:
            out.append(module_name)
    return out


# -- 14. Bokeh: a patch refers to the page's models without copying all their refs (``PATCH-DOC``)
#: Every update a server sends (``patch_doc.create``) first made a set of the document's ~500
#: synced models and then a ``Ref`` for each (``Serializer.__init__``), to tell which models
#: the browser already has: ~9 % of a loaded server's time (py-spy, 7 users moving κ), for
#: updates that name a handful of models. The serializer asks the document instead, for the
#: models the update names: the same test (in the document, not new since the last sync), the
#: same refs, the same message.
def _patch_serializer():
    from bokeh.core.serialization import Serializer
    from bokeh.model import Model

    class SyncedRefsSerializer(Serializer):
        """A :class:`Serializer` whose references are the document's synced models, looked
        up one at a time (``models``: the document's ``DocumentModelManager``)."""

        def __init__(self, models, **params) -> None:
            super().__init__(**params)
            self._models = models

        def _synced(self, obj) -> bool:
            if not isinstance(obj, Model):
                return False
            models = self._models
            return models._models.get(obj._id) is obj and obj not in models._new_models

        def has_ref(self, obj) -> bool:
            return id(obj) in self._references or self._synced(obj)

        def get_ref(self, obj):
            ref = self._references.get(id(obj))
            if ref is None and self._synced(obj):
                ref = self._references[id(obj)] = obj.ref
            return ref

    return SyncedRefsSerializer


def install_lean_patch_serializer() -> bool:
    """Create each ``PATCH-DOC`` with :func:`_patch_serializer`'s serializer; ``False`` where
    skipped (an untested version)."""
    if not _enabled("bokeh", "lean patch serializer"):
        return False
    from bokeh.document.json import PatchJson
    from bokeh.protocol.messages.patch_doc import patch_doc

    # Installed once per process: the class is marked, not the method (a test may wrap the
    # method meanwhile to watch what is sent, and a server started later keeps its wrapper).
    if patch_doc.__dict__.get("vibring_lean_create") is not None:
        return True
    original = patch_doc.__dict__["create"].__func__
    serializer_class = _patch_serializer()

    def create(cls, events, **metadata):
        header = cls.create_header()
        if not events:
            raise ValueError("PATCH-DOC message requires at least one event")
        docs = {event.document for event in events}
        if len(docs) != 1:
            raise ValueError("PATCH-DOC message configured with events for more than one "
                             "document")
        [doc] = docs
        serializer = serializer_class(doc.models)
        patch_json = PatchJson(events=serializer.encode(events))
        doc.models.flush_synced(lambda model: not serializer.has_ref(model))
        msg = cls(header, metadata, patch_json)
        msg.add_buffers(*serializer.buffers)
        return msg

    create.vibring_original = original
    patch_doc.create = classmethod(create)
    patch_doc.vibring_lean_create = create
    return True


def check_patch_serializer() -> None:
    """``patch_doc.create`` is still the body above with Bokeh's serializer over the synced
    references; the serializer still keeps its refs by ``id`` behind ``get_ref``/``has_ref``;
    the synced references are still the document's models not new since the last sync."""
    from bokeh.core.serialization import Serializer
    from bokeh.document.models import DocumentModelManager
    from bokeh.protocol.messages.patch_doc import patch_doc

    create = patch_doc.__dict__["create"].__func__
    source = inspect.getsource(getattr(create, "vibring_original", create))
    for text in ("serializer = Serializer(references=doc.models.synced_references)",
                 "patch_json = PatchJson(events=serializer.encode(events))",
                 "doc.models.flush_synced(lambda model: not serializer.has_ref(model))",
                 "msg = cls(header, metadata, patch_json)",
                 "msg.add_buffers(*serializer.buffers)"):
        if text not in source:
            raise InternalChanged(f"bokeh patch_doc.create no longer has {text!r}")
    sources = {name: inspect.getsource(getattr(Serializer, name))
               for name in ("__init__", "has_ref", "get_ref", "add_ref", "encode")}
    expected = {"__init__": "self._references = {id(obj): obj.ref for obj in references}",
                "has_ref": "return id(obj) in self._references",
                "get_ref": "return self._references.get(id(obj))",
                "add_ref": "self._references[id(obj)] = ref",
                "encode": "ref = self.get_ref(obj)"}
    for name, text in expected.items():
        if text not in sources[name]:
            raise InternalChanged(f"bokeh Serializer.{name} no longer has {text!r}")
    synced = inspect.getsource(DocumentModelManager.synced_references.fget)
    if "self._models.values() if model not in self._new_models" not in synced:
        raise InternalChanged("bokeh's synced references are no longer the document's models "
                              "not new since the last sync")
    from bokeh.model import Model

    if "return Ref(id=self._id)" not in inspect.getsource(Model.ref.fget):
        raise InternalChanged("bokeh Model.ref is no longer Ref(id=self._id)")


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
    if not _enabled("panel", "no busy count"):
        return False
    if not isinstance(Syncable.__dict__.get("_busy__ignore"), _EveryEvent):
        Syncable._busy__ignore = _EveryEvent()
    return True


def check_busy_count() -> None:
    """``Syncable._process_events`` still counts an event busy only if it is not in
    ``_busy__ignore``, and Panel's busy flag still has no other reader than its indicators."""
    source = inspect.getsource(Syncable._process_events)
    if ("if any(e for e in events if e not in self._busy__ignore):" not in source
            or "state._add_busy_event(busy_event_id)" not in source):
        raise InternalChanged("panel Syncable._process_events no longer skips the events in "
                              "_busy__ignore")
    from panel.io.state import _state

    if "indicator.value = self.busy" not in inspect.getsource(_state._update_busy):
        raise InternalChanged("panel state._update_busy no longer only sets the indicators")


# -- 16. Bokeh/Panel: a new session handed a page built ahead (``create_session_if_needed``) ---
#: Building a page's Bokeh models (~480, ~1 s here, more under load) was the larger part of a
#: join even with its explorer built ahead (:mod:`app.spare`). The whole page can be built
#: ahead instead: into a document of its own, with a stand-in session context whose request
#: is a copy of the last page's with the same link (its path and query; no cookies or
#: headers). ``create_session_if_needed`` makes each new session's document with
#: ``Document()``, the first thing it does: for a new session whose query has a page built
#: ahead, that call returns the page's document, so every reference Panel keeps to it stays
#: true. The session context Bokeh then makes is the real one; what Panel read from the
#: stand-in's request (the location and the URL prefix) is read again from the real request
#: (:func:`adopt_built_ahead`), and the build hook (7) skips the build.
_BUILT_AHEAD: contextvars.ContextVar = contextvars.ContextVar("vibring_built_ahead",
                                                              default=None)
_spare_ids = itertools.count(1)
#: What a page's build reads of its request (Panel: the location, the URL prefix, the route),
#: copied from the last page's for the stand-in; its query arguments are copied as well.
_BUILD_READS = ("protocol", "host", "uri", "path", "query", "app_path", "route_params")


def install_pages_built_ahead(take) -> bool:
    """Hand a new session the document ``take(arguments)`` returns for its request's query
    arguments (name → list of bytes, as ``pn.state.session_args``), if any (a
    :class:`concurrent.futures.Future` instead: the page is being built; its session waits
    for it and asks again); ``False`` where skipped (an untested version, or without the
    session build thread, 7)."""
    if not (_enabled("bokeh", "pages built ahead") and _enabled("panel", "pages built ahead")):
        return False
    import asyncio
    import concurrent.futures

    from bokeh.document import Document
    from bokeh.server import contexts
    from bokeh.util.token import get_token_payload

    if build_pool() is None:
        return False
    ApplicationContext = contexts.ApplicationContext
    create = getattr(ApplicationContext.create_session_if_needed, "vibring_original", None)
    create = create or ApplicationContext.create_session_if_needed

    def new_document():
        doc = _BUILT_AHEAD.get()
        if doc is None:
            return Document()
        _BUILT_AHEAD.set(None)
        return doc

    async def create_session_if_needed(self, session_id, request=None, token=None):
        doc, waited, started = None, None, time.perf_counter()
        new = (request is not None and session_id and session_id not in self._sessions
               and session_id not in self._pending_sessions)
        if new:
            payload = get_token_payload(token) if token else {}
            arguments = contexts._RequestProxy(request, arguments=payload.get("arguments"),
                                               cookies={}, headers={}).arguments
            doc = take(arguments)
            if isinstance(doc, concurrent.futures.Future):  # being built: wait, then take it
                await asyncio.wait([asyncio.wrap_future(doc)])  # (a failed build: no page)
                waited = time.perf_counter() - started
                doc = take(arguments)
                doc = None if isinstance(doc, concurrent.futures.Future) else doc
        reset = _BUILT_AHEAD.set(doc)  # (None: Bokeh's own Document())
        try:
            session = await create(self, session_id, request, token)
        finally:
            unused = doc is not None and _BUILT_AHEAD.get() is doc  # (the session existed)
            _BUILT_AHEAD.reset(reset)
            if unused:
                discard_built_ahead(doc)
        if new:  # what a join waited for, in the operator's log
            how = ("its page was built for it" if doc is None else "it took the page ready"
                   if waited is None else f"it took the page after {waited:.2f} s of its build")
            made_log.info("session made in %.2f s: %s", time.perf_counter() - started, how)
        return session

    create_session_if_needed.vibring_original = create
    ApplicationContext.create_session_if_needed = create_session_if_needed
    contexts.Document = new_document
    return True


def build_ahead(session_context):
    """A page built now, as ``session_context``'s application builds one for a request like
    its (the same path and query): a document no session has yet (call on the build thread,
    7). :func:`discard_built_ahead` frees one that is never handed to a session."""
    from bokeh.document import Document
    from bokeh.server.contexts import BokehSessionContext, _RequestProxy
    from panel.io.application import Application

    server_context = session_context.server_context
    application = server_context.application_context.application
    doc = Document()
    stand_in = BokehSessionContext(f"vibring-built-ahead-{next(_spare_ids)}", server_context,
                                   doc, logout_url=session_context.logout_url)
    request = session_context.request
    source = getattr(request, "_request", None)  # what the page's build reads, no more: not
    copy = None if source is None else types.SimpleNamespace(**{  # another user's cookies
        name: value for name in _BUILD_READS if (value := getattr(source, name, None))
        is not None})
    stand_in._request = _RequestProxy(copy, arguments=dict(request.arguments), cookies={},
                                      headers={})
    doc._session_context = weakref.ref(stand_in)
    doc.vibring_built_ahead = stand_in  # keeps it alive (the document's is a weak reference)
    doc.vibring_when_adopted = []
    getattr(Application, "vibring_initialize", Application.initialize_document)(application,
                                                                              doc)
    if pulls_through_here():  # (elsewhere nothing would send it)
        serialize_ahead(doc)
    return doc


def serialize_ahead(doc) -> None:
    """Serialize ``doc`` now, off the server's thread, for the first page that pulls it (8):
    ~0.25 s of the join's time here idle, several times that on a busy server. Kept only
    until the document changes: every change of a document's models, roots or title goes
    through its ``callbacks.trigger_on_change`` (held ones too), and the first drops it."""
    callbacks = doc.callbacks
    trigger = callbacks.trigger_on_change

    def changed(event):
        drop_serialized_ahead(doc)
        trigger(event)

    doc.vibring_serialized = doc.to_json()
    callbacks.trigger_on_change = changed


def drop_serialized_ahead(doc) -> None:
    """Forget ``doc``'s serialization ahead (:func:`serialize_ahead`), if any."""
    doc.vibring_serialized = None
    callbacks = getattr(doc, "callbacks", None)
    if callbacks is not None and "trigger_on_change" in vars(callbacks):
        del callbacks.trigger_on_change


def take_serialized_ahead(doc):
    """``doc`` as :func:`serialize_ahead` serialized it (a ``Serialized``), if it has not
    changed since, else ``None``; a page pulls it once."""
    serialized = getattr(doc, "vibring_serialized", None)
    if serialized is not None:
        drop_serialized_ahead(doc)
    return serialized


def is_built_ahead(doc) -> bool:
    """Whether ``doc`` is a page built ahead that no session has taken yet."""
    return getattr(doc, "vibring_built_ahead", None) is not None


def when_adopted(doc, callback) -> None:
    """Call ``callback()`` when a session takes ``doc`` (at once if it is not built ahead)."""
    if is_built_ahead(doc):
        doc.vibring_when_adopted.append(callback)
    else:
        callback()


def adopt_built_ahead(application, doc, session_context) -> None:
    """``doc`` is ``session_context``'s now: read again what Panel took from the stand-in's
    request, and run the callbacks waiting for a real session."""
    from panel.io.location import _get_location_params
    from panel.io.state import set_curdoc
    from panel.io.state import state as panel_state
    from panel.util import edit_readonly

    doc.vibring_built_ahead = None
    waiting, doc.vibring_when_adopted = doc.vibring_when_adopted, []
    panel_state._thread_id_[doc] = threading.get_ident()
    application._set_session_prefix(doc)
    request = getattr(session_context.request, "_request", None)
    location = panel_state._locations.get(doc)
    with set_curdoc(doc):
        if location is not None and request is not None:
            params = _get_location_params(request.protocol, request.host, request.uri)
            with edit_readonly(location):
                location.param.update(params)
        for callback in waiting:
            callback()


def discard_built_ahead(doc) -> None:
    """Free a page built ahead that no session took, as Bokeh ends a session: the document is
    destroyed, then its session-destroyed callbacks run (with its stand-in context; Panel's
    cleanup relies on that order)."""
    stand_in = getattr(doc, "vibring_built_ahead", None)
    if stand_in is None:
        return
    doc.vibring_built_ahead = None
    doc.vibring_when_adopted, doc.vibring_when_sent = [], []
    drop_serialized_ahead(doc)
    callbacks, doc.session_destroyed_callbacks = doc.session_destroyed_callbacks, set()
    doc.destroy(None)
    for callback in callbacks:
        try:
            callback(stand_in)
        except Exception:
            log.exception("a page built ahead could not be released")


def check_pages_built_ahead() -> None:
    """``create_session_if_needed`` still makes the session's document with ``Document()``
    before it awaits anything, a context's request still comes from ``_RequestProxy``, and
    Panel still reads the location and URL prefix it re-reads."""
    from bokeh.server.contexts import ApplicationContext, _RequestProxy

    create = ApplicationContext.create_session_if_needed
    source = inspect.getsource(getattr(create, "vibring_original", create))
    made, awaited = source.find("doc = Document()"), source.find("await ")
    if not 0 <= made < awaited:
        raise InternalChanged("create_session_if_needed no longer makes its document with "
                              "Document() before its first await")
    try:
        given = _RequestProxy(None, arguments={"kappa": [b"0.5"]}, cookies={}, headers={})
        taken = given.arguments == {"kappa": [b"0.5"]}
    except Exception:
        taken = False
    if not taken:
        raise InternalChanged("bokeh's _RequestProxy no longer keeps the arguments it is given")
    from panel.io import location
    from panel.io.application import Application
    from panel.io.state import state as panel_state

    if not (hasattr(location, "_get_location_params") and hasattr(panel_state, "_locations")
            and hasattr(Application, "_set_session_prefix")):
        raise InternalChanged("panel no longer reads the location and prefix as tested")
    from bokeh.document.callbacks import DocumentCallbackManager

    routes = {"a model's change": inspect.getsource(DocumentCallbackManager.notify_change),
              "add_root": inspect.getsource(Document.add_root),
              "remove_root": inspect.getsource(Document.remove_root),
              "the title": inspect.getsource(Document.set_title)}
    for change, source in routes.items():  # what serialize_ahead's cache is dropped by
        if ".trigger_on_change(" not in source:
            raise InternalChanged(f"bokeh no longer reports {change} through "
                                  "trigger_on_change")
