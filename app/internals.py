"""Every use of a private Panel or BokehJS internal, quarantined here (nowhere else).

Each workaround buys measured time on the slider's update path (docs/performance.md) and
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

import functools
import html
import inspect
import logging

import bokeh
import panel as pn
from bokeh.document import Document
from bokeh.models import CustomJS
from panel.reactive import Syncable

log = logging.getLogger("vibring.internals")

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


#: Workarounds a failing check turned off when the server started (:func:`check_at_start`):
#: name → why.
turned_off: dict[str, str] = {}


def _enabled(package: str, what: str) -> bool:
    if what in turned_off:  # (said once, when the server started)
        return False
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
#: (Chrome CPU profile, docs/performance.md). Skipping writes of unchanged text keeps exactly the text the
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
#: :func:`install_request_limits`; :func:`app.serve.sessions.admit`).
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


def workaround_checks() -> dict:
    """Each workaround's name (as it asks :func:`_enabled`) → its library and the check of
    the internal it relies on. The BokehJS ones (3, 6) are checked in the browser by the
    tests; 12 serves the tests only."""
    return {"respond_immediately": ("panel", check_debounce),
            "answer_in_one_message": ("panel", check_change_event),
            "widen_value_box": ("panel", check_value_box),
            "LiveHTML": ("panel", check_html_update),
            "request limits": ("panel", check_doc_route),
            "release_links": ("panel", check_link_registry),
            "lean property updates": ("panel", check_property_updates),
            "class defaults cache": ("bokeh", check_class_defaults),
            "plain-text descriptions": ("panel", check_text_descriptions),
            "lean patch serializer": ("bokeh", check_patch_serializer),
            "no busy count": ("panel", check_busy_count)}


def check_at_start() -> dict[str, str]:
    """Check every workaround's internal when the server starts (~25 ms), before any is
    installed: one that is not as tested, or whose library is outside the tested range, is
    turned off with one logged line (the explorer works without it, only slower). Returns
    the workarounds turned off, name → why."""
    for what, (package, check) in workaround_checks().items():
        if what in turned_off:
            continue
        if not tested(package):
            version = pn.__version__ if package == "panel" else bokeh.__version__
            why = f"{package} {version} is outside the tested range {TESTED[package]}"
        else:
            try:
                check()
                continue
            except Exception as error:  # InternalChanged, or the internal is gone altogether
                why = f"{type(error).__name__}: {error}"
        turned_off[what] = why
        _warned.add(what)  # (this line says it: not again at its first use)
        log.warning("workaround %r turned off at start: %s", what, why)
    return dict(turned_off)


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
    check_property_updates()
    check_class_defaults()
    check_text_descriptions()
    check_open_sessions()
    check_patch_serializer()
    check_busy_count()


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
#: (``app.serve.sessions``) would stay up for the next server of a test run;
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
