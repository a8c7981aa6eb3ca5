"""The browser window's width, for the phone layout.

The server cannot know how wide the page is; this invisible component reports the window's
width once the page is drawn and again when a resize crosses :data:`NARROW_PX`, and when the
page's first paint is done (``painted``: what is below the fold follows it). On a narrow
window it also collapses the template's sidebar (the toggle in the header opens it again), so a
phone first shows the headline and the plots, not the controls.
"""

from __future__ import annotations

import param
from panel.custom import JSComponent

#: Below this window width [px] the explorer stacks everything in one column.
NARROW_PX = 760

_ESM = """
export function render({ model }) {
  const narrow = () => window.innerWidth < NARROW
  const report = () => {
    model.width = window.innerWidth
    // For tests and snapshots: the page has measured itself (its layout may follow).
    document.documentElement.setAttribute('data-vibring-width', String(window.innerWidth))
  }
  // The template's sidebar starts open; on a phone it would cover the plots.
  const sidebar = document.getElementById('sidebar')
  const toggle = document.getElementById('sidebar-toggle')
  if (narrow() && sidebar && sidebar.classList.contains('show')) {
    sidebar.classList.remove('show')
    if (toggle) toggle.setAttribute('aria-expanded', 'false')
  }
  report()
  // A frame after the first one has begun: the page is painted, and what follows the first
  // paint may come (a hidden tab paints nothing: it comes when shown, or after 3 s at most).
  const painted = () => { if (!model.painted) model.painted = true }
  requestAnimationFrame(() => requestAnimationFrame(painted))
  setTimeout(painted, 3000)
  let was = narrow(), timer = null
  const resized = () => {
    clearTimeout(timer)
    timer = setTimeout(() => { if (narrow() !== was) { was = narrow(); report() } }, 250)
  }
  window.addEventListener('resize', resized)
  model.on('remove', () => window.removeEventListener('resize', resized))
  const el = document.createElement('div')
  el.setAttribute('aria-hidden', 'true')
  return el
}
""".replace("NARROW", str(NARROW_PX))


class Viewport(JSComponent):
    """Reports ``width`` [px] of the browser window (0 until the page is drawn)."""

    width = param.Integer(default=0, bounds=(0, None), doc="Browser window width [px].")
    painted = param.Boolean(default=False, doc="The page's first paint is done.")

    _esm = _ESM

    def __init__(self, **params):
        params.setdefault("height", 0)
        params.setdefault("margin", 0)
        super().__init__(**params)

    @property
    def narrow(self) -> bool:
        return 0 < self.width < NARROW_PX
