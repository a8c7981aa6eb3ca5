"""A design input's slider: a label, a typed-value box, a "?" help and a native range input,
in one component (:class:`NumberSlider`).

Panel's ``EditableFloatSlider`` is a composite: a column of a row of a label and a spinner,
a noUiSlider, a jslink between them and, beside it, a help icon with its tooltip: ~11 Bokeh
models a slider, ~100 of the first page's ~360, each serialised, sent and built in the
browser on every join (issue 26: a lighter page), and three workarounds (its value box
widened, its jslinks released when a session closes, its echo answered in one message) and a
browser script that named its handles for screen readers. This component is one model (and
its data model), built on Panel's public ``JSComponent``: the browser's own
``<input type="range">`` is keyboard-operable and named by its ``aria-label``; the box and
the range say the help as their ``aria-description``, and show it on keyboard focus until
the first key that works them.

The server stays the judge: the range sends numbers within its span, the box sends any
number typed (beyond the span too) and any other text as a message (:meth:`on_typed`), which
the state refuses with its message beside the control. Nothing typed is shown as HTML.
"""

from __future__ import annotations

import param
from panel.custom import JSComponent

from app.ui import theme

#: Longest typed text taken from the browser [characters] (no number needs more).
MAX_TYPED_CHARS = 64

_CSS = f"""
:host {{ font-family: {theme.FONT}; font-size: 13px; }}
.vr-head {{ display: flex; align-items: center; gap: 6px; min-height: 26px; }}
.vr-title {{ flex: 1 1 auto; }}
.vr-box {{ width: 76px; flex: 0 0 auto; font: inherit; font-weight: bold; padding: 2px 4px;
  border: 1px solid #ccc; border-radius: 3px; background: #fff; }}
.vr-box:focus {{ outline: 2px solid {theme.BLUE}; outline-offset: 1px; }}
.vr-help {{ display: inline-block; margin-left: 4px; width: 14px; height: 14px; line-height: 14px;
  text-align: center; font-size: 10px; border: 1px solid #888; border-radius: 50%;
  color: #555; cursor: help; user-select: none; }}
.vr-range {{ width: 100%; margin: 6px 0 2px 0; accent-color: {theme.BLUE}; }}
.vr-range:focus-visible {{ outline: 2px solid {theme.BLUE}; outline-offset: 2px; }}
.vr-tip {{ position: fixed; z-index: 1000; max-width: 300px; padding: 6px 8px;
  background: #fff; color: #222; border: 1px solid #bbb; border-radius: 4px;
  box-shadow: 0 2px 6px rgba(0,0,0,.2); font-size: 12px; white-space: normal; }}
.vr-tip[hidden] {{ display: none; }}
"""



class NumberSlider(JSComponent):
    """A slider with its label, a typed-value box and its help, in one model.

    ``value`` is in the control's display units; any number may be typed (the range's span
    ``start``-``end`` is where the handle goes); other text typed is given to the
    :meth:`on_typed` callbacks, as typed, for the server to answer.
    """

    value = param.Number(default=0.0, allow_None=True, doc="The value shown [display unit].")
    start = param.Number(default=0.0, doc="Left end of the range.")
    end = param.Number(default=1.0, doc="Right end of the range.")
    step = param.Number(default=0.01, doc="A step of the range, and of an arrow key.")
    format = param.String(default="0.00[0000]", doc="Decimals the box shows: `0.00[0000]`, the "
                                                      "step's, then up to four more.")
    label = param.String(default="", doc="The control's name, shown and given to readers.")
    description = param.String(default="", doc="The help (plain text).")
    disabled = param.Boolean(default=False)

    #: Its script: ``slider.js``, an ES module that needs no build, given as Panel's
    #: ``_bundle`` too, so a page loads it once as a file (``/components/...``) instead of
    #: receiving its text with each slider and compiling it (Sucrase) once per slider: 70 ms
    #: of the browser's first-page build for the page's ten such components
    #: (docs/performance.md). Its CSS (from :mod:`app.ui.theme`) is its stylesheet.
    _esm = _bundle = "slider.js"
    _stylesheets = [_CSS]

    def __init__(self, **params):
        super().__init__(**params)
        self._typed_callbacks: list = []
        self.on_msg(self.receive)

    def on_typed(self, callback) -> None:
        """Call ``callback(text)`` with what is typed in the box when it is not a number."""
        self._typed_callbacks.append(callback)

    def receive(self, event) -> None:
        """A message from the browser: ``{"typed": text}`` (anything else is ignored)."""
        data = getattr(event, "data", event)
        text = data.get("typed") if isinstance(data, dict) else None
        if not isinstance(text, str):
            return
        for callback in self._typed_callbacks:
            callback(text[:MAX_TYPED_CHARS])
