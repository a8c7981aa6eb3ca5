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

_ESM = """
const NUMBER = /^[+-]?(\\d+\\.?\\d*|\\.\\d+)(e[+-]?\\d+)?$/i
export function render({ model, el }) {
  const style = document.createElement('style')
  style.textContent = CSS
  const head = document.createElement('div')
  head.className = 'vr-head'
  const title = document.createElement('span')
  title.className = 'vr-title'
  const box = document.createElement('input')
  Object.assign(box, {type: 'text', className: 'vr-box', inputMode: 'decimal',
                      autocomplete: 'off', spellcheck: false})
  const help = document.createElement('span')
  help.className = 'vr-help'
  help.textContent = '?'
  help.setAttribute('aria-hidden', 'true')
  const range = document.createElement('input')
  Object.assign(range, {type: 'range', className: 'vr-range'})
  range.setAttribute('data-vibring-label', '1')
  const tip = document.createElement('div')
  tip.className = 'vr-tip'
  tip.setAttribute('role', 'tooltip')
  tip.hidden = true
  const name = document.createElement('span')
  title.append(name, help)
  head.append(title, box)
  el.append(style, head, range, tip)

  const digits = () => {  // '0.00[0000]': 2 decimals, up to 4 more where the value has them
    const m = /^0\\.?(0*)(?:\\[(0*)\\])?$/.exec(model.format || '')
    return m ? [m[1].length, (m[2] || '').length] : [2, 4]
  }
  const text = (v) => {
    if (v === null || v === undefined || !Number.isFinite(v)) return ''
    const [fixed, extra] = digits()
    let s = v.toFixed(fixed + extra)
    if (s.includes('.')) {
      let [whole, part] = s.split('.')
      part = part.replace(/0+$/, '').padEnd(fixed, '0')
      s = part ? `${whole}.${part}` : whole
    }
    return s
  }
  const aria = (v) => {
    range.setAttribute('aria-valuenow', String(v))
    range.setAttribute('aria-valuemin', String(model.start))
    range.setAttribute('aria-valuemax', String(model.end))
    range.setAttribute('aria-valuetext', text(v))
  }
  const showValue = () => {
    const v = model.value
    box.value = text(v)
    if (v !== null && Number.isFinite(v)) range.value = String(v)
    aria(v)
  }
  const show = () => {
    name.textContent = `${model.label}:`
    range.min = String(model.start)
    range.max = String(model.end)
    range.step = String(model.step)
    for (const e of [box, range]) {
      e.setAttribute('aria-label', model.label)
      e.setAttribute('aria-description', model.description)
      e.disabled = model.disabled
    }
    if (!tip.hidden) tip.textContent = model.description
    showValue()
  }
  // The help: on hover of the "?", and on keyboard focus until the first key that works it.
  const place = (anchor) => {
    const r = anchor.getBoundingClientRect()
    tip.style.left = `${Math.max(4, r.left)}px`
    tip.style.top = `${r.bottom + 4}px`
  }
  // Its text is in the page only while it shows (readers have it as the description).
  const showTip = (anchor) => { tip.textContent = model.description; place(anchor); tip.hidden = false }
  const hideTip = () => { tip.hidden = true; tip.textContent = '' }
  help.addEventListener('mouseenter', () => showTip(head))
  help.addEventListener('mouseleave', hideTip)
  help.addEventListener('click', () => tip.hidden ? showTip(head) : hideTip())
  for (const e of [box, range]) {
    e.addEventListener('focus', () => { if (e.matches(':focus-visible')) showTip(range) })
    e.addEventListener('blur', hideTip)
    e.addEventListener('keydown', (ev) => { if (ev.key !== 'Tab' && ev.key !== 'Shift') hideTip() })
  }
  range.addEventListener('input', () => {
    const v = Number(range.value)
    box.value = text(v)
    aria(v)
    model.value = v
  })
  const commit = () => {
    const typed = box.value.trim()
    if (NUMBER.test(typed) && Number.isFinite(Number(typed))) {
      const v = Number(typed)
      if (v === model.value) { showValue(); return }
      model.value = v
      if (Number(typed) >= model.start && Number(typed) <= model.end) range.value = String(v)
      aria(v)
    } else {
      model.send_msg({typed: box.value})
    }
  }
  box.addEventListener('keydown', (ev) => { if (ev.key === 'Enter') commit() })
  box.addEventListener('change', commit)
  model.on('value', showValue)
  model.on(['label', 'start', 'end', 'step', 'format', 'description', 'disabled'], show)
  show()
}
""".replace("CSS", repr(_CSS).replace("\\n", " "))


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

    _esm = _ESM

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
