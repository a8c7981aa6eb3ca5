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


class Viewport(JSComponent):
    """Reports ``width`` [px] of the browser window (0 until the page is drawn)."""

    width = param.Integer(default=0, bounds=(0, None), doc="Browser window width [px].")
    painted = param.Boolean(default=False, doc="The page's first paint is done.")
    narrow_below = param.Integer(default=NARROW_PX, constant=True,
                                 doc="Below this window width [px] the page is narrow.")

    #: Its script, an ES module served as a file (Panel's ``_bundle``: see app/ui/slider.py).
    _esm = _bundle = "viewport.js"

    def __init__(self, **params):
        params.setdefault("height", 0)
        params.setdefault("margin", 0)
        super().__init__(**params)

    @property
    def narrow(self) -> bool:
        return 0 < self.width < NARROW_PX
