"""BokehJS workarounds (3, 6 of docs/patches.md), installed into a page's document as scripts
run on document ready; checked in the browser by the tests."""

from __future__ import annotations


from bokeh.document import Document
from bokeh.models import CustomJS
from .guard import enabled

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
    if doc is None or not enabled("bokeh", "stylesheet fix"):
        return
    doc.js_on_event("document_ready", CustomJS(code=SKIP_UNCHANGED_STYLESHEET_WRITES))


# -- 6. BokehJS: screen readers and keyboard ("?" icons of Panel's inputs, the file chooser) --
#: Marker set on each slider's range input (by :mod:`app.ui.slider`; tests look for it).
LABELLED = "data-vibring-label"
#: Marker set on the page's root element once this pass has run (tests wait for it).
DONE = "data-vibring-accessible"

ACCESSIBILITY = """
const helps = HELPS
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
// The "?" help shows when its control gets keyboard focus (not a mouse's: a drag left it over
// plot (a)'s title and legend, issue 28 #9), not only on mouse hover, and goes at the first
// key that works the control (an arrow, a digit, Escape) or when focus leaves; its text is
// the control's accessible description.
const helpOnFocus = (icon, targets, help) => {
  icon.setAttribute('aria-hidden', 'true')
  const show = () => icon.dispatchEvent(new Event('mouseenter'))
  const hide = () => icon.dispatchEvent(new Event('mouseleave'))
  for (const t of targets) {
    if (help) t.setAttribute('aria-description', help)
    t.addEventListener('focus', () => { if (t.matches(':focus-visible')) show() })
    t.addEventListener('blur', hide)
    t.addEventListener('keydown', (e) => { if (e.key !== 'Tab' && e.key !== 'Shift') hide() })
  }
}
const fix = () => {
  const seq = sequence()
  // The file chooser is below the fold: it follows the first paint (Explorer.show_rest).
  const chooser = (el) => el.tagName === 'INPUT' && el.type === 'file' &&
                          !el.hasAttribute('data-vr-chunked')  // the dropper names its own
  const file = seq.some(chooser)
  if (!file && tries++ < 100) { setTimeout(fix, 100); return }
  for (const el of seq) {
    if (chooser(el)) {
      el.setAttribute('aria-label', FILE_LABEL)
    } else if (el.tagName === 'INPUT' && has(el, 'bk-input')) {
      const root = el.getRootNode()
      const title = root.querySelector && root.querySelector('label')
      const name = title ? title.textContent.trim().replace(/:$/, '') : ''
      const icon = root.querySelector && root.querySelector('.bk-description')
      if (name && icon) helpOnFocus(icon, [el], helps[name])
    }
  }
  document.documentElement.setAttribute('DONE', '1')
}
fix()
""".replace("DONE", DONE)


def install_accessibility(doc: Document | None, helps: dict[str, str],
                          file_label: str) -> None:
    """Screen-reader names and keyboard help for Panel's inputs, run once the page is drawn
    (the sliders name themselves, :mod:`app.ui.slider`):

    - each "?" help of a text box or menu (``helps``: control name → text) becomes the
      control's accessible description and shows when the control gets keyboard focus,
      until its first key;
    - the file chooser gets ``file_label``.
    """
    if doc is None or not enabled("bokeh", "accessibility"):
        return
    import json

    code = (ACCESSIBILITY.replace("HELPS", json.dumps(helps))
            .replace("FILE_LABEL", json.dumps(file_label)))
    doc.js_on_event("document_ready", CustomJS(code=code))
