"""Sidebar controls: one widget per design input, grouped as in the report, with an error line.

Widgets show display units (N/µm for k_b, µF for C); values are converted to SI before they
reach the core.
"""

from __future__ import annotations

import math

import panel as pn

from vibring_core._validation import format_range
from vibring_core.design import PARAMETER_INFO, Design

from . import theme

#: name → (display unit, factor display→SI, widget kind, slider start, end, step, format)
CONTROL_SPECS = {
    "kappa": ("-", 1.0, "slider", 0.05, 0.99, 0.01, "0.00"),
    "capacitance": ("µF", 1e-6, "float", None, None, 0.1, None),
    "rated_voltage": ("V", 1.0, "float", None, None, 10.0, None),
    "alpha": ("-", 1.0, "slider", 0.0, 0.6, 0.01, "0.00"),
    "link_angle": ("deg", 1.0, "slider", 10.0, 80.0, 0.5, "0.0"),
    "deflection_ratio": ("-", 1.0, "slider", 0.0001, 0.01, 0.0001, "0.0000"),
    "beta": ("-", 1.0, "slider", 0.3, 0.95, 0.01, "0.00"),
    "f_nb": ("Hz", 1.0, "slider", 100.0, 5000.0, 10.0, "0"),
    "k_b": ("N/µm", 1e6, "slider", 10.0, 1000.0, 1.0, "0"),
    "eta_b": ("-", 1.0, "slider", 0.0, 0.1, 0.001, "0.000"),
    "f_in": ("N", 1.0, "slider", 1.0, 100.0, 1.0, "0"),
    "f_min": ("Hz", 1.0, "float", None, None, 1.0, None),
    "f_max": ("Hz", 1.0, "float", None, None, 100.0, None),
    "points": ("-", 1.0, "int", None, None, 100, None),
}

GROUPS = (
    ("Stack and shunt", ("kappa", "capacitance", "rated_voltage")),
    ("Compression cage", ("alpha", "link_angle", "deflection_ratio")),
    ("Driveline", ("beta", "f_nb", "k_b", "eta_b", "f_in")),
    ("Frequency grid", ("f_min", "f_max", "points")),
)


def label(name: str) -> str:
    """``κ, stack coupling factor [-]``: symbol, name and display unit."""
    symbol, text, _, _ = PARAMETER_INFO[name]
    return f"{symbol}, {text} [{CONTROL_SPECS[name][0]}]"


def description(name: str) -> str:
    """Tooltip: the parameter's doc, the report reference and the valid range."""
    p = Design.param[name]
    _, _, _, ref = PARAMETER_INFO[name]
    unit, factor = CONTROL_SPECS[name][:2]
    low, high = p.bounds
    rng = format_range(None if low is None else low / factor,
                       None if high is None else high / factor, p.inclusive_bounds)
    optional = " Leave empty for none." if p.allow_None else ""
    return f"{p.doc} Report: {ref}. Valid: {rng} {unit}.{optional}"


def to_display(name: str, value):
    if value is None or CONTROL_SPECS[name][2] == "int":
        return value
    return value / CONTROL_SPECS[name][1]


def to_si(name: str, value):
    """Display value → SI; slider steps like 0.7 + 5 × 0.01 are cleaned to 12 significant
    digits (0.75, not 0.7499999999999999), which keeps any typed value's precision."""
    if value is None:
        return None
    if CONTROL_SPECS[name][2] == "int":
        return int(value)
    value = float(value)
    if math.isfinite(value):
        value = float(f"{value:.12g}")
    return value * CONTROL_SPECS[name][1]


def make_widget(name: str, value):
    """The widget of one design input, showing ``value`` (SI) in display units."""
    unit, factor, kind, start, end, step, fmt = CONTROL_SPECS[name]
    p = Design.param[name]
    common = dict(label=label(name), sizing_mode="stretch_width", margin=(2, 4, 2, 8))
    shown = to_display(name, value)
    if kind == "slider":
        low, high = p.bounds
        # A fixed width (not stretch) gives the typed-value box a quarter of it: 4-5 digits.
        common.pop("sizing_mode")
        return pn.widgets.EditableFloatSlider(
            start=start, end=end, step=step, value=shown, format=fmt, width=272,
            fixed_start=low / factor, fixed_end=high / factor, **common)
    common["description"] = description(name)
    if kind == "int":
        return pn.widgets.IntInput(value=shown, step=step, **common)
    return pn.widgets.FloatInput(value=shown, step=step, **common)


#: Panel waits this long after a browser change before running its Python callback
#: (``Syncable._debounce``, 50 ms by default) so that bursts coalesce. The explorer's whole
#: server-side update takes ~5 ms, so its controls answer at once; changes that arrive while
#: one is being handled still coalesce (Panel keeps the latest value of each property).
DEBOUNCE_MS = 0


def respond_immediately(widget) -> None:
    """Drop Panel's debounce of browser changes for ``widget`` and its parts."""
    for part in widget.select(pn.widgets.Widget):
        part._debounce = DEBOUNCE_MS


def help_icon(name: str):
    """A tooltip icon with the description, for widgets that have no ``description``."""
    return pn.widgets.TooltipIcon(value=description(name), margin=(24, 6, 0, 0), width=18)


class Controls(pn.viewable.Viewer):
    """All design widgets with an error line under each."""

    def __init__(self, design: Design, on_change, **params):
        super().__init__(**params)
        self._on_change = on_change
        self._syncing = False
        self.widgets = {}
        self.errors = {}
        self._shown: dict = {}  # what each widget shows (display units), to skip no-op syncs
        self._shown_errors: dict = {}
        for name in CONTROL_SPECS:
            w = make_widget(name, getattr(design, name))
            respond_immediately(w)
            self._shown[name] = w.value
            w.param.watch(self._changed, "value")
            self.widgets[name] = w
            self.errors[name] = pn.pane.HTML("", visible=False, css_classes=["vr-error"],
                                             stylesheets=[theme.ERROR_CSS],
                                             margin=(0, 10), name=f"error_{name}",
                                             sizing_mode="stretch_width")
        self.cards = [
            pn.Card(*[pn.Column(self._with_help(n), self.errors[n], margin=0) for n in names],
                    title=title, collapsible=False, sizing_mode="stretch_width",
                    margin=(4, 2))
            for title, names in GROUPS
        ]

    def _with_help(self, name):
        w = self.widgets[name]
        if "description" in w.param:
            return w
        return pn.Row(w, help_icon(name), margin=0, sizing_mode="stretch_width")

    def _changed(self, event):
        if self._syncing:
            return
        name = next(n for n, w in self.widgets.items() if w is event.obj)
        self._shown[name] = event.new
        self._on_change({name: to_si(name, event.new)})

    def show(self, design: Design, errors: dict[str, str]) -> None:
        """Show the design's values (last good state) and the current error messages.

        Only what differs is sent: on an ordinary slider move nothing here changes.
        """
        values = design.inputs()
        self._syncing = True
        try:
            for name, w in self.widgets.items():
                target = to_display(name, values[name])
                shown = self._shown[name]
                if target is None or shown is None or isinstance(target, int):
                    same = target == shown
                else:
                    same = math.isclose(target, shown, rel_tol=1e-12, abs_tol=0.0)
                if not same:
                    w.value = target
                    self._shown[name] = target
        finally:
            self._syncing = False
        for name, pane in self.errors.items():
            message = errors.get(name)
            if self._shown_errors.get(name) == message:
                continue
            self._shown_errors[name] = message
            unit, factor = CONTROL_SPECS[name][:2]
            if message and factor != 1.0:  # the core speaks SI; this control does not
                message = f"{message} (SI units; this control is in {unit})"
            pane.object = f"⚠ {message}" if message else ""
            pane.visible = bool(message)

    def __panel__(self):
        return pn.Column(*self.cards, sizing_mode="stretch_width")
