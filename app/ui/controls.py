"""Sidebar controls: one widget per design input, grouped as the design declares, with an
error line under each.

Everything about a control (label, tooltip, slider range, step, display unit) comes from the
parameter's declaration on :class:`vibring_core.Design` (param's slots and its
:class:`~vibring_core.design.Spec`). Widgets show display units (N/µm for k_b, µF for C);
values are converted to SI before they reach the core.

The update path is one way: a widget change goes to the state (``on_change``); the explorer
writes a value back into a widget only when the state changed it (a preset, a link, a
rejected value), never as an echo.
"""

from __future__ import annotations

import html
import math

import panel as pn
import param

from vibring_core.design import GRID, LIMITS, Design, is_choice
from vibring_core.units import ENGINEERING, UnitSystem
from vibring_core.validation import format_range

from app.ui import theme
from app.ui.cards import lazy_card
from app.ui.widgets import Choice, HTML, TextBox
from app.patches.panel import respond_immediately
from app.ui.slider import NumberSlider
from vibring_core.links import is_integer_parameter, option_flag, parse_number, quoted


def label(p: param.Parameter, units: UnitSystem = ENGINEERING) -> str:
    """``κ, stack coupling factor [-]``: symbol, name and its unit in ``units`` (a choice:
    its name)."""
    if is_choice(p):
        return p.label[0].upper() + p.label[1:]
    return f"{p.spec.symbol}, {p.label} [{p.spec.unit_in(units)}]"


def display_interval(p: param.Parameter, units: UnitSystem = ENGINEERING) -> str:
    """The valid range in ``units`` without the unit, e.g. ``(0, 1e+07]``."""
    factor = p.spec.size_in(units)
    low, high = p.bounds or (None, None)
    return format_range(None if low is None else low / factor,
                        None if high is None else high / factor, p.inclusive_bounds)


def display_range(p: param.Parameter, units: UnitSystem = ENGINEERING) -> str:
    """The valid range in ``units``, e.g. ``(0, 1e+07] N/µm``."""
    unit = p.spec.unit_in(units)
    interval = display_interval(p, units)
    return interval if unit == "-" else f"{interval} {unit}"


def description(p: param.Parameter, units: UnitSystem = ENGINEERING) -> str:
    """Tooltip: the parameter's doc, the report reference and the valid range, in ``units``
    (the doc's SI unit is restated in the control's: issue 28 #6)."""
    if is_choice(p):
        return f"{p.doc} Report: {p.spec.reference}."
    optional = " Leave empty for none." if p.allow_None else ""
    doc = p.doc
    if p.spec.unit_in(units) != p.spec.unit:
        doc = doc.replace(f"[{p.spec.unit}]", f"[{p.spec.unit_in(units)}]")
    return f"{doc} Report: {p.spec.reference}. Valid: {display_range(p, units)}.{optional}"


def to_display(p: param.Parameter, value, units: UnitSystem = ENGINEERING):
    """SI value → the control's value (in ``units``)."""
    if value is None or is_integer_parameter(p) or is_choice(p):
        return value
    return value / p.spec.size_in(units)


def to_si(p: param.Parameter, value, units: UnitSystem = ENGINEERING):
    """A control's value (in ``units``) → SI; slider steps like 0.7 + 5 × 0.01 are cleaned to
    12 significant digits (0.75, not 0.7499999999999999), which keeps any typed value's
    precision."""
    if value is None or is_choice(p):
        return value
    if is_integer_parameter(p):
        return int(value)
    value = float(value)
    if math.isfinite(value):
        value = float(f"{value:.12g}")
    si = value * p.spec.size_in(units)
    return float(f"{si:.15g}") if math.isfinite(si) and si != value else si


#: Optional decimals a slider's box shows beyond its step's (a typed 0.995 shows as 0.995).
EXTRA_DECIMALS = 4


def number_format(step: float) -> str:
    """A slider's number format: the decimals of its step, then up to
    :data:`EXTRA_DECIMALS` more where the value has them (``0.01`` → ``0.00[0000]``: 0.7
    shows as 0.70, 0.995 as 0.995)."""
    decimals = max(0, -math.floor(math.log10(step) + 1e-9))
    fixed = "" if decimals == 0 else "0" * decimals
    return f"0.{fixed}[{'0' * EXTRA_DECIMALS}]" if fixed else f"0.[{'0' * EXTRA_DECIMALS}]"


def box_text(p: param.Parameter, value, units: UnitSystem = ENGINEERING) -> str:
    """What a number box shows for ``value`` (SI): the value in ``units`` with up to 12
    significant digits, empty for none."""
    shown = to_display(p, value, units)
    if shown is None:
        return ""
    return str(shown) if is_integer_parameter(p) else f"{shown:.12g}"


def box_value(p: param.Parameter, text: str):
    """A number box's text as a display value: ``None`` if empty, the number if it is a plain
    number, else the text itself (the state refuses it with the parameter's message)."""
    text = (text or "").strip()
    if text == "":
        return None
    try:
        return parse_number(text, is_integer_parameter(p))
    except ValueError:
        return text


def slider_settings(p: param.Parameter, value, units: UnitSystem = ENGINEERING) -> dict:
    """A slider's label, span, step, number format and value in ``units``."""
    factor = p.spec.size_in(units)
    step = p.step / factor
    soft_low, soft_high = p.softbounds
    return dict(label=label(p, units), start=soft_low / factor, end=soft_high / factor,
                step=step, format=number_format(step), value=to_display(p, value, units))


def make_widget(p: param.Parameter, value, units: UnitSystem = ENGINEERING):
    """The widget of one design input, showing ``value`` (SI) in ``units``."""
    common = dict(margin=(2, 4, 2, 8))
    if p.spec.control == "select":
        return Choice(options=list(p.objects), value=value, description=description(p),
                      sizing_mode="stretch_width", label=label(p), **common)
    if p.spec.control == "slider":
        # Any typed value reaches the state (beyond the range too), which accepts it or says
        # why not beside the control.
        return NumberSlider(sizing_mode="stretch_width", description=description(p, units),
                            **slider_settings(p, value, units), **common)
    # A text box, parsed on the server: the browser's number boxes silently turn "2.5" into
    # 25, "0,8" into 08 and an empty box into NaN; here every text gets an answer.
    return TextBox(value=box_text(p, value, units), placeholder="none" if p.allow_None else "",
                   label=label(p, units), description=description(p, units),
                   sizing_mode="stretch_width", **common)


#: A control placed straight in its card [px]: its own margin plus the 10 px a wrapping
#: column gave it (top, right, bottom, left), so the page keeps its look without one.
CARD_CHILD_MARGIN = (12, 14, 12, 18)

#: Groups whose card starts collapsed (the ratings the checks use and the frequency grid:
#: rarely changed); their controls are sent to the browser only once the card is first
#: opened (:func:`app.ui.cards.lazy_card`: 12 + 8 fewer models to build, send and draw on
#: every join). A message about one of their values opens the card.
COLLAPSED = {LIMITS, GRID}


class ErrorLines(dict):
    """Each input's error line (name → pane), made when first asked for: a Panel pane is ~2 ms
    of a join to build, and most inputs never have a message."""

    def __missing__(self, name: str) -> HTML:
        pane = self[name] = HTML("", visible=False, css_classes=["vr-error"],
                                          stylesheets=[theme.ERROR_CSS,
                                                       theme.CONTROL_ERROR_CSS],
                                          margin=(0, 10), name=f"error_{name}",
                                          sizing_mode="stretch_width")
        return pane


class Controls(pn.viewable.Viewer):
    """A widget and an error line for every input of the design's class, in its groups.

    An input's error line is made and joins its card, just below the control, the first time
    it has something to say (then it is hidden and shown): a page starts without ~30 empty
    panes, ~60 fewer models to build, send and draw on every join, and ~30 fewer Panel
    objects to make (:class:`ErrorLines`).
    """

    def __init__(self, design: Design, on_change, units: UnitSystem = ENGINEERING, **params):
        super().__init__(**params)
        self._on_change = on_change
        #: The unit system the controls speak (:meth:`set_units`).
        self.units = units
        self._relabelling = False
        self.parameters = type(design).input_parameters()
        self.widgets: dict[str, pn.widgets.Widget] = {}
        self.errors: dict[str, HTML] = ErrorLines()
        self._names: dict[int, str] = {}
        self._shown_errors: dict[str, str | None] = {}
        self._received: dict = {}  # the last value each widget sent, in display units
        self._said_with: dict = {}  # the value each shown message was about (as received)
        values = design.inputs()
        for name, p in self.parameters.items():
            w = make_widget(p, values[name], units)
            respond_immediately(w)
            w.param.watch(self._changed, "value")
            if isinstance(w, NumberSlider):  # text typed in its box that is not a number
                w.on_typed(lambda text, name=name, p=p: self._received_value(
                    name, box_value(p, text)))
            self.widgets[name] = w
            self._names[id(w)] = name
        #: Each input's control (its widget, placed in its card), shown or hidden with its
        #: error line.
        self.rows = {n: self._with_help(n) for n in self.parameters}
        self.cards = []
        self._card_of: dict[str, pn.Card] = {}
        for title, names in type(design).groups().items():
            rows = [self.rows[n] for n in names]
            if title in COLLAPSED:  # its controls reach the browser once it is opened
                card = lazy_card(title, rows)
            else:
                card = pn.Card(*rows, title=title, collapsible=False,
                               sizing_mode="stretch_width", margin=(4, 2))
            self.cards.append(card)
            self._card_of.update(dict.fromkeys(names, card))
        #: Controls hidden from the start (the hand-tuned circuit's values) join their card
        #: the first time they show: 6 fewer models on every join.
        self._absent: set[str] = set()
        self.show_applicable(design)
        for name, row in self.rows.items():
            card = self._card_of[name]
            if not row.visible and any(o is row for o in card.objects):
                card.objects = [o for o in card.objects if o is not row]
                self._absent.add(name)

    def show_applicable(self, design: Design) -> None:
        """Show the circuit-value boxes (R, L, C_n) only where they apply: tuned by hand, and
        the ones the chosen circuit has (the headline gives the values of a tuned circuit)."""
        manual = getattr(design, "shunt_tuning", None) == "manual"
        wanted = set(Design.MANUAL_VALUES.get(getattr(design, "shunt", None), ()))
        for name in {n for values in Design.MANUAL_VALUES.values() for n in values}:
            if name in self.rows:
                visible = manual and name in wanted
                if visible and name in self._absent:  # its first showing: it joins its card
                    self._join_card(name)
                if self.rows[name].visible != visible:
                    self.rows[name].visible = visible
                    self._show_error_line(name)

    def _join_card(self, name: str) -> None:
        """Put the control of ``name`` in its card, in the group's order (after the controls
        before it and their error lines)."""
        self._absent.discard(name)
        card = self._card_of[name]
        order = [n for n in self.parameters if self._card_of[n] is card]
        before = set(order[:order.index(name)])
        at = 0
        for i, o in enumerate(card.objects):
            if any(o is self.rows[n] or o is self.errors.get(n) for n in before):
                at = i + 1
        card.insert(at, self.rows[name])

    def show_cards(self) -> None:
        """Show a card only while one of its controls shows (a ring as built hides every
        control of some groups)."""
        for card in self.cards:
            names = [n for n, c in self._card_of.items() if c is card]
            visible = any(self.rows[n].visible for n in names)
            if card.visible != visible:
                card.visible = visible

    def _show_error_line(self, name: str) -> None:
        """The error line of ``name`` visible when it has a message and its control shows."""
        pane = self.errors.get(name)
        if pane is None:  # never had a message: nothing to show or hide
            return
        visible = bool(self._shown_errors.get(name)) and self.rows[name].visible
        card = self.card_of(name)
        if visible and card.collapsed:  # a message is seen: a collapsed card opens (ratings;
            card.collapsed = False  # its controls are filled in as it opens)
        if visible and not any(o is pane for o in card.objects):  # its first message
            card.insert(card.objects.index(self.rows[name]) + 1, pane)
        if pane.visible != visible:
            pane.visible = visible

    def card_of(self, name: str) -> pn.Card:
        """The card that holds the control of ``name``."""
        return self._card_of[name]

    def _with_help(self, name):
        w = self.widgets[name]  # (every control carries its help: its description)
        w.margin = CARD_CHILD_MARGIN  # where a wrapping column would have put it
        return w

    def set_units(self, units: UnitSystem, design: Design) -> None:
        """Speak ``units``: every control's label, span, step, tooltip and value (the design's,
        SI) restated in them (call under ``pn.io.hold``). The values written are not changes
        of the design: they reach no one."""
        if units is self.units:
            return
        old, self.units = self.units, units
        values = design.inputs()
        self._relabelling = True
        try:
            for name, p in self.parameters.items():
                w = self.widgets[name]
                if is_choice(p):
                    continue
                if p.spec.control == "slider":
                    w.param.update(**slider_settings(p, values[name], units),
                                   description=description(p, units))
                else:
                    w.param.update(label=label(p, units), description=description(p, units),
                                   value=box_text(p, values[name], units))
                self._received.pop(name, None)
                said = self._said_with.get(name)
                if isinstance(said, float) and math.isfinite(said):  # a refused number
                    self._said_with[name] = said * p.spec.size_in(old) / p.spec.size_in(units)
        finally:
            self._relabelling = False
        for name, message in self._shown_errors.items():  # restated, about the same value
            if message:
                text = self.in_display_units(name, message, self._said_with.get(name, ...))
                self.errors[name].object = f"⚠ {html.escape(text, quote=False)}"

    def is_box(self, name: str) -> bool:
        return self.parameters[name].spec.control == "box"

    def _changed(self, event):
        if self._relabelling:  # the same value restated in other units: no change
            return
        name = self._names[id(event.obj)]
        self._received_value(name, box_value(self.parameters[name], event.new)
                             if self.is_box(name) else event.new)

    def _received_value(self, name: str, received) -> None:
        """A value (in display units) or a text that is not one, received from the control of
        ``name``: the state takes it or refuses it with its message."""
        p = self.parameters[name]
        self._received[name] = received
        if isinstance(received, str):  # not a number: the design refuses it, with its message
            self._on_change({name: received})
            return
        self._on_change({name: to_si(p, received, self.units)})

    def shows(self, name: str, value) -> bool:
        """Whether the widget of ``name`` shows ``value`` (SI)."""
        p, w = self.parameters[name], self.widgets[name]
        if self.is_box(name):
            return w.value == box_text(p, value, self.units)
        return to_si(p, w.value, self.units) == value

    def show_values(self, design: Design, names) -> None:
        """Write the design's value into those widgets of ``names`` that do not show it (a
        preset, a link, a rejection: the state set or kept the value). The widget a value came
        from already shows it and is left alone (no echo)."""
        values = design.inputs()
        for name in names:
            p, w = self.parameters[name], self.widgets[name]
            if not self.shows(name, values[name]):
                w.value = (box_text(p, values[name], self.units) if self.is_box(name)
                           else to_display(p, values[name], self.units))

    def show_errors(self, errors: dict[str, str]) -> None:
        """Show each message beside its control; hide the others. Only changes are sent."""
        for name in self.parameters:
            message = errors.get(name)
            if self._shown_errors.get(name) == message:
                continue
            self._shown_errors[name] = message
            if message:
                self._said_with[name] = self._received.get(name, ...)
                message = self.in_display_units(name, message, self._said_with[name])
                self.errors[name].object = f"⚠ {html.escape(message, quote=False)}"
            elif name in self.errors:
                self.errors[name].object = ""
            self._show_error_line(name)

    def in_display_units(self, name: str, message: str, received=...) -> str:
        """The core's message (SI) as this control speaks: a range error is restated in the
        control's unit with the value it ``received`` (in that unit; ``...``: none)."""
        p = self.parameters[name]
        if is_choice(p):
            return message
        if message.startswith(f"{name} must be "):
            if received is None:
                return f"{name} needs a value in {display_range(p, self.units)}"
            if isinstance(received, str):
                what = "an integer" if is_integer_parameter(p) else "a number"
                return (f"{name} must be {what} in {display_range(p, self.units)}; got "
                        f"{quoted(received)}")
        unit = p.spec.unit_in(self.units)
        if unit == "-":
            return message
        if message.startswith(f"{name} must be in ") and isinstance(received, (int, float)):
            return (f"{name} must be in {display_range(p, self.units)}; got {received:g} "
                    f"{unit}")
        if p.spec.size_in(self.units) == 1.0:
            return message
        return f"{message} (SI units; this control is in {unit})"

    def __panel__(self):
        return pn.Column(*self.cards, sizing_mode="stretch_width")


def controls_markdown(design_class: type[Design] = Design) -> str:
    """The controls table of docs/explorer.md, from the declaration (a test keeps the page equal
    to it)."""
    rows = ["| group | control | unit | valid | slider | link key, CLI option | report |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for group, names in design_class.groups().items():
        for name in names:
            p = design_class.param[name]
            factor = p.spec.display_factor
            if is_choice(p):
                options = ", ".join(f"`{o}`" for o in p.objects)
                rows.append(f"| {group} | {p.label} | - | {options} | menu | "
                            f"`{p.spec.key or name}`, `{option_flag(name, p)}` | "
                            f"{p.spec.reference} |")
                continue
            slider = (f"{p.softbounds[0] / factor:g} – {p.softbounds[1] / factor:g}"
                      if p.spec.control == "slider" else "number box")
            optional = " (optional)" if p.allow_None else ""
            rows.append(f"| {group} | {p.spec.symbol}, {p.label} | {p.spec.display_unit} | "
                        f"{display_interval(p)}{optional} | {slider} | "
                        f"`{p.spec.key or name}`, `{option_flag(name, p)}` | "
                        f"{p.spec.reference} |")
    return "\n".join(rows)
