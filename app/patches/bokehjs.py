"""BokehJS workarounds (3, 6 of docs/patches.md), installed into a page's document as scripts
run on document ready; checked in the browser by the tests."""

from __future__ import annotations


from bokeh.document import Document
from bokeh.models import CustomJS
from .guard import enabled

# -- 3. BokehJS: stylesheet writes, unchanged ones skipped, positions after the paint ---------
#: Marker set on the patched prototype (tests look for it).
MARKER = "__vibring_skip_unchanged__"

#: Every renderer of a Bokeh plot (glyphs, axes, grids, title) and every canvas panel rewrites
#: its ``position`` stylesheet (``data-css="position"``) on every paint (BokehJS 3.9
#: ``core/dom.ts``: ``InlineStyleSheet._update`` sets ``textContent`` unconditionally; a
#: glyph renderer's position is its data's screen box, so it changes with the data). Each
#: write invalidates the styles of the page, and the next visual property read of the same
#: paint (``getComputedStyle``, every ``get_line_color``/``get_text_color``) forces Chromium
#: to resolve them again: 3-4 ms each, eight to ten a κ step (a Chrome trace: ``UpdateLayoutTree``
#: from ``_get_css_value``, "Style rule change" on ``bk-GlyphRenderer``).
#:
#: The fix, on the one internal: a write of unchanged text is skipped (nothing to do), and a
#: changed *position* is written in a task of its own after the current one (``setTimeout``
#: 0), so the paints of a frame (one animation-frame callback a plot: a microtask after each
#: would still dirty the styles between two plots) read styles that stay clean. What a
#: renderer's element shows is drawn on the canvas, so what is seen is the same; the
#: elements take their new boxes a task later, and a synchronous read of a renderer
#: element's own box in between sees the box before it (Bokeh's legend does that for its
#: click areas; the explorer has no Bokeh legend). Other sheets (layouts, widgets) are
#: written at once, as before. Measured in Chromium (``docs/performance.md``): κ key →
#: painted p50 126.0 → 101.7 ms, 90 presses each, pages alternating, the same server.
#: If the internal is missing, the page says so in the console.
SKIP_UNCHANGED_STYLESHEET_WRITES = f"""
const dom = (typeof Bokeh !== "undefined" && Bokeh.require) ? Bokeh.require("core/dom") : null
const proto = dom != null && dom.InlineStyleSheet != null ? dom.InlineStyleSheet.prototype : null
if (proto == null || typeof proto._update !== "function") {{
  console.warn("vibring: BokehJS InlineStyleSheet._update not found; stylesheet fix not applied")
}} else if (!proto.{MARKER}) {{
  const update = proto._update
  let pending = new Map(), armed = false
  const flush = () => {{
    armed = false
    const writes = pending
    pending = new Map()
    for (const [sheet, css] of writes) {{
      if (sheet.el.textContent !== css) update.call(sheet, css)
    }}
  }}
  proto._update = function (css) {{
    if (this.el.dataset.css === "position") {{
      if (pending.has(this) || this.el.textContent !== css) {{
        pending.set(this, css)
        if (!armed) {{ armed = true; setTimeout(flush, 0) }}
      }}
    }} else if (this.el.textContent !== css) {{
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
