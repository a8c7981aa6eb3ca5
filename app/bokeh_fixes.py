"""A browser-side fix for BokehJS 3.9 that the explorer installs in every page.

Every renderer of a Bokeh plot (glyphs, axes, grids, title, legend) rewrites its ``position``
stylesheet on every paint, with the same text when nothing moved
(``core/dom.ts``: ``InlineStyleSheet._update`` sets ``textContent`` unconditionally). Each
write makes Chromium re-resolve the styles of that plot's shadow root, and the next visual
property read (``getComputedStyle``, which BokehJS does per line, fill and text visual)
forces it. With five plots that was ~35 ms of main-thread work per slider step, measured
with a Chrome CPU profile (see README, Performance). Skipping writes of unchanged text is
behaviour-preserving: the stylesheet keeps exactly the text it would have been given.
"""

from __future__ import annotations

from bokeh.document import Document
from bokeh.models import CustomJS

#: Marker set on the patched prototype (tests look for it).
MARKER = "__vibring_skip_unchanged__"

SKIP_UNCHANGED_STYLESHEET_WRITES = f"""
const dom = (typeof Bokeh !== "undefined" && Bokeh.require) ? Bokeh.require("core/dom") : null
const proto = dom != null && dom.InlineStyleSheet != null ? dom.InlineStyleSheet.prototype : null
if (proto != null && typeof proto._update === "function" && !proto.{MARKER}) {{
  const update = proto._update
  proto._update = function (css) {{
    if (this.el.textContent !== css) {{
      update.call(this, css)
    }}
  }}
  proto.{MARKER} = true
}}
"""


def install(doc: Document | None) -> None:
    """Run the fix in the browser once ``doc`` is ready (no-op without a document)."""
    if doc is None:
        return
    doc.js_on_event("document_ready", CustomJS(code=SKIP_UNCHANGED_STYLESHEET_WRITES))
