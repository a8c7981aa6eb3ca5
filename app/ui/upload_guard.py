"""A file chosen in the browser is checked for size *before* it is sent.

Bokeh's file chooser reads the whole file and sends it base64-encoded in one websocket
message; a named-designs file over ~750 kB passed the server's 1 MB message limit, the
server closed the socket (1006) and the page went dead without a word. This script, run
once the page is drawn (Bokeh's public ``document_ready`` event) and until the chooser has
come (it follows the first paint), stops the chooser's
``change`` before Bokeh reads a file over the limit, clears the chooser and says why beside
it (as text: a file's name is untrusted). The server checks the size again
(:func:`app.ui.named.from_json`): a browser need not run this script.
"""

from __future__ import annotations

import json

from bokeh.models import CustomJS

GUARD = """
const most = MOST, what = WHAT
let tries = 0, found = false
const guard = (el) => {
  // The load-frame dropper (app.ui.dropper) sends files in pieces, with its own limits.
  if (el.__vrSizeGuard || el.hasAttribute('data-vr-chunked')) return
  el.__vrSizeGuard = true
  found = true
  // A capture listener on the target runs before Bokeh's own (registered earlier, bubbling).
  el.addEventListener('change', (event) => {
    const root = el.getRootNode()
    let note = root.querySelector && root.querySelector('.vr-file-note')
    const big = Array.from(el.files || []).find(f => f.size > most)
    if (!big) { if (note) note.remove(); return }
    event.stopImmediatePropagation()
    el.value = ''
    if (!note) {
      note = document.createElement('div')
      note.className = 'vr-file-note'
      note.setAttribute('role', 'alert')
      note.style.cssText = 'color:#b00020;font-size:12px;margin-top:2px'
      el.after(note)
    }
    note.textContent = `⚠ ${big.name}: ${big.size} bytes is more than a ${what} may be ` +
                       `(${most} bytes); nothing was sent`
  }, true)
}
const scan = (root) => {
  for (const el of root.querySelectorAll('*')) {
    if (el.tagName === 'INPUT' && el.type === 'file') guard(el)
    if (el.shadowRoot) scan(el.shadowRoot)
  }
}
scan(document)
// Choosers drawn later (a card filled when opened) are guarded when first touched: pointer
// and focus events cross shadow roots, and come before the file dialog opens.
for (const type of ['pointerdown', 'focusin', 'dragenter']) {
  document.addEventListener(type, (event) => {
    const el = event.composedPath()[0]
    if (el && el.tagName === 'INPUT' && el.type === 'file') guard(el)
  }, true)
}
// The named-designs chooser is below the fold: it follows the first paint
// (Explorer.show_rest); looked for until it is there (then the page says so: tests wait).
const rescan = () => {
  scan(document)
  if (found) document.documentElement.setAttribute('data-vibring-guarded', '1')
  else if (tries++ < 100) setTimeout(rescan, 100)
}
rescan()
setTimeout(() => scan(document), 2000)
"""


def install_upload_guard(doc, most_bytes: int, what: str) -> None:
    """Guard every file chooser of ``doc``'s page: a file over ``most_bytes`` is refused in
    the browser with a note naming ``what`` the file should be; no-op without a document."""
    if doc is None:
        return
    code = GUARD.replace("MOST", str(int(most_bytes))).replace("WHAT", json.dumps(what))
    doc.js_on_event("document_ready", CustomJS(code=code))
