"""Which knob matters: how far peak FT moves when each slider input moves by ± its tolerance
(a tornado chart, largest first), from one batched call
(:func:`vibring_core.design_space.sample_peak_ft`: peak FT only).

Each input is moved alone, the ring re-tuned to it (as moving its slider does); the
tolerance is the spread set in the Tolerances group where there is one, else
:data:`DEFAULT_TOLERANCES`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import panel as pn
from bokeh.models import ColumnDataSource, FactorRange, HoverTool, Span
from bokeh.plotting import figure
from bokeh.transform import dodge

from vibring_core import Design
from vibring_core.design_space import sample_peak_ft

from app import theme
from app.figures import lean_all

#: Input → (width, "relative" or "absolute") when no spread is set for it. F_in is left out:
#: FT is a ratio of forces and does not depend on it.
DEFAULT_TOLERANCES = {
    "kappa": (0.02, "relative"), "alpha": (0.05, "relative"), "beta": (0.02, "relative"),
    "link_angle": (1.0, "absolute"), "deflection_ratio": (0.10, "relative"),
    "f_nb": (0.05, "relative"), "k_b": (0.10, "relative"), "eta_b": (0.002, "absolute"),
    "capacitance": (0.05, "relative"),
}


@dataclass(frozen=True)
class Sensitivity:
    """``low``/``high``: peak FT change [dB] with the input at ``value − tol`` / ``+ tol``,
    per input, sorted by the larger magnitude (largest first); ``text``: each tolerance as
    shown (``±2 %``, ``±1 deg``); ``nominal``: this design's peak FT [dB]."""

    names: tuple
    labels: tuple
    low: np.ndarray
    high: np.ndarray
    nominal: float


def tolerance_text(name: str, width: float, kind: str) -> str:
    spec = Design.param[name].spec
    if kind == "relative":
        return f"±{width * 100:.3g} %"
    unit = "" if spec.display_unit == "-" else f" {spec.display_unit}"
    return f"±{width / spec.display_factor:.3g}{unit}"


def sensitivity(design: Design, tolerances: dict | None = None) -> Sensitivity:
    """Peak FT change for every input of :data:`DEFAULT_TOLERANCES` the design has
    (``tolerances`` overrides: name → (width, kind))."""
    widths = {**DEFAULT_TOLERANCES, **(tolerances or {})}
    names = [n for n in widths if getattr(design, n) is not None]
    nominal = {n: float(getattr(design, n)) for n in names}
    rows = 2 * len(names)
    columns = {n: np.full(rows + 1, nominal[n]) for n in names}
    for i, name in enumerate(names):
        width, kind = widths[name]
        step = width * abs(nominal[name]) if kind == "relative" else width
        low, high = Design.param[name].bounds
        columns[name][2 * i] = max(nominal[name] - step, low)
        columns[name][2 * i + 1] = min(nominal[name] + step, high)
    peaks = sample_peak_ft(design, **columns)
    base = float(peaks[-1])
    low, high = peaks[0:rows:2] - base, peaks[1:rows:2] - base
    order = np.argsort(-np.maximum(np.abs(low), np.abs(high)), kind="stable")
    labels = tuple(f"{Design.param[names[i]].spec.symbol} "
                   f"{tolerance_text(names[i], *widths[names[i]])}" for i in order)
    return Sensitivity(tuple(names[i] for i in order), labels, low[order], high[order], base)


class SensitivityView(pn.viewable.Viewer):
    """The tornado chart: one bar pair per input, largest on top."""

    def __init__(self, **params):
        super().__init__(**params)
        self.source = ColumnDataSource(data={"label": [], "low": [], "high": [], "zero": [],
                                             "low_text": [], "high_text": []},
                                       name="source_sensitivity")
        fig = figure(height=265, min_width=270, sizing_mode="stretch_width",
                     y_range=FactorRange(factors=[]), tools="save", toolbar_location="right",
                     name="plot_sensitivity", min_border_left=64, min_border_right=12,
                     min_border_top=8, min_border_bottom=40, output_backend="canvas",
                     title="Sensitivity: peak FT, each input ± tolerance")
        fig.title.text_font_size = "13px"
        fig.title.text_font_style = "bold"
        fig.toolbar.logo = None
        fig.xaxis.axis_label = "Δ peak FT [dB]  (blue: input − tol, red: input + tol)"
        fig.xaxis.axis_label_text_font_style = "normal"
        fig.xaxis.axis_label_text_font_size = "12px"
        fig.yaxis.major_label_text_font_size = "11px"
        low = fig.hbar(y=dodge("label", -0.2, range=fig.y_range), left="zero", right="low",
                       height=0.38, source=self.source, fill_color=theme.BLUE, line_color=None)
        high = fig.hbar(y=dodge("label", 0.2, range=fig.y_range), left="zero", right="high",
                        height=0.38, source=self.source,
                        fill_color=theme.VERMILLION, line_color=None, fill_alpha=0.75)
        fig.add_layout(Span(location=0.0, dimension="height", line_color=theme.GREY,
                            line_width=1.0))
        fig.add_tools(HoverTool(renderers=[low, high], tooltips=[
            ("input", "@label"), ("− tol", "@low_text"), ("+ tol", "@high_text")]))
        fig.ygrid.visible = False
        self.figure = lean_all(fig)
        self.layout = pn.pane.Bokeh(fig, sizing_mode="stretch_width", min_width=270,
                                    margin=(0, 4))

    def draw(self, result: Sensitivity) -> None:
        labels = list(reversed(result.labels))  # a y factor axis runs bottom to top
        low, high = result.low[::-1], result.high[::-1]
        self.source.data = {"label": labels, "low": low, "high": high,
                            "zero": np.zeros(len(labels)),
                            "low_text": [f"{v:+.2f} dB" for v in low],
                            "high_text": [f"{v:+.2f} dB" for v in high]}
        if list(self.figure.y_range.factors) != labels:
            self.figure.y_range.factors = labels

    def __panel__(self):
        return self.layout


class SensitivityPanel(pn.viewable.Viewer):
    """The tornado chart, following the design once it rests (:class:`~app.jobs.AfterRest`:
    an analysis view a drag need not pay for on every step), computed on a worker thread."""

    def __init__(self, **params):
        super().__init__(**params)
        from app.jobs import AfterRest, Job

        self.view = SensitivityView()
        self.job = Job(lambda key, result: self.view.draw(result), self._failed)
        self.rest = AfterRest()
        self.tolerances: dict = {}
        self._pending = None

    def follow(self, design: Design) -> None:
        key = (tuple(design.inputs().items()), tuple(sorted(self.tolerances.items())))
        if key in (self.job.wanted, self._pending):
            return
        self._pending = key
        values, tolerances, cls = design.inputs(), dict(self.tolerances), type(design)
        doc = pn.state.curdoc

        def run():
            # On a worker thread even on the batched path (~10 ms): inline, it held every
            # other session's update on the server's thread for as long.
            self._pending = None
            self.job.request(key, lambda: sensitivity(cls(**values), tolerances), slow=True,
                             doc=doc)

        self.rest.call(doc, run)

    def _failed(self, key, exc) -> None:
        self.view.figure.title.text = f"Sensitivity: not available here ({exc})"[:120]

    def __panel__(self):
        return self.view
