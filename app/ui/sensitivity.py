"""Which knob matters, drawn: the tornado chart of peak FT moved by each input ± its
tolerance, largest first, in one of two labelled meanings ("as built" or "re-tuned"; the
numbers are :mod:`vibring_core.local_sensitivity`'s), and beside it the Sobol indices under
the Tolerances card's spreads. Re-tuned, the inputs move by the spread set in the Tolerances
group where there is one, else by their declared default tolerance.
"""

from __future__ import annotations

import html

import numpy as np
import panel as pn
from bokeh.models import ColumnDataSource, FactorRange, HoverTool, Span
from bokeh.plotting import figure
from bokeh.transform import dodge

from vibring_core import Design
from vibring_core.local_sensitivity import MODES, Sensitivity, sensitivity
from vibring_core.units import ENGINEERING, UnitSystem

from app.ui import theme
from app.ui.figures import lean_all
from app.ui.widgets import HTML


def caption_html(mode: str, problem: str | None = None) -> str:
    """The tornado's caption: what moved, what the bars' colours mean (or why there are none)."""
    if problem is not None:
        return "⚠ Not available here: " + html.escape(problem, quote=False)
    what = ("each part ± its tolerance alone, the circuit's values fixed" if mode == "as built"
            else "each design input ± its tolerance alone, the ring and circuit re-tuned")
    return (f"{what}; <span style='color:{theme.BLUE}'>■</span> blue: input − tol, "
            f"<span style='color:{theme.VERMILLION}'>■</span> orange: input + tol")


def _moved_text(value: float) -> str:
    return "unstable or undamped" if not np.isfinite(value) else f"{value:+.2f} dB"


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
                     title="Sensitivity: peak FT")
        fig.title.text_font_size = "13px"
        fig.title.text_font_style = "bold"
        fig.toolbar.logo = None
        fig.xaxis.axis_label = "Δ peak FT [dB]"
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
        # What the bars are, under the chart: an HTML line wraps where the canvas's title and
        # axis label were cut at 1280×800 (issue 28 #5).
        self.caption = HTML(caption_html(MODES[0]), name="sensitivity_caption",
                                    margin=(0, 10), sizing_mode="stretch_width",
                                    styles={"font-size": "12px", "color": "#444"})
        self.layout = pn.Column(pn.pane.Bokeh(fig, sizing_mode="stretch_width", min_width=270,
                                              margin=(0, 4)), self.caption,
                                sizing_mode="stretch_width", margin=0)

    def draw(self, result: Sensitivity, units: UnitSystem = ENGINEERING) -> None:
        """The bars of ``result``, each labelled with its tolerance in ``units``."""
        labels = list(reversed(result.labels(units)))  # a y factor axis runs bottom to top
        low, high = result.low[::-1], result.high[::-1]
        self.source.data = {"label": labels, "low": low, "high": high,
                            "zero": np.zeros(len(labels)),
                            "low_text": [_moved_text(v) for v in low],
                            "high_text": [_moved_text(v) for v in high]}
        if list(self.figure.y_range.factors) != labels:
            self.figure.y_range.factors = labels

    def __panel__(self):
        return self.layout


#: Saltelli base samples of the page's Sobol indices (n·(D+2) builds: 2048 for two spreads,
#: ~0.2 s here).
SOBOL_N = 512


class SobolView:
    """Which tolerance to tighten: first-order and total Sobol indices of the peak FT under
    the Tolerances card's spreads (:func:`vibring_core.global_sensitivity.sobol_indices`),
    beside the tornado, with the sentence that says what they mean. Built on first use."""

    def __init__(self):
        self.source = ColumnDataSource(data={"label": [], "s1": [], "st": [], "zero": [],
                                             "s1_text": [], "st_text": []},
                                       name="source_sobol")
        fig = figure(height=200, min_width=270, sizing_mode="stretch_width",
                     y_range=FactorRange(factors=[]), x_range=(0.0, 1.0), tools="save",
                     toolbar_location="right", name="plot_sobol", min_border_left=64,
                     min_border_right=12, min_border_top=8, min_border_bottom=40,
                     output_backend="canvas",
                     title="Global: share of the peak-FT variance under the spreads")
        fig.title.text_font_size = "13px"
        fig.title.text_font_style = "bold"
        fig.toolbar.logo = None
        fig.xaxis.axis_label = "Sobol index (dark: alone, S1; light: with interactions, ST)"
        fig.xaxis.axis_label_text_font_style = "normal"
        fig.xaxis.axis_label_text_font_size = "12px"
        total = fig.hbar(y=dodge("label", 0.0, range=fig.y_range), left="zero", right="st",
                         height=0.7, source=self.source, fill_color=theme.SKY,
                         line_color=None, fill_alpha=0.6)
        first = fig.hbar(y=dodge("label", 0.0, range=fig.y_range), left="zero", right="s1",
                         height=0.4, source=self.source, fill_color=theme.BLUE,
                         line_color=None)
        fig.add_tools(HoverTool(renderers=[total, first], tooltips=[
            ("part", "@label"), ("alone (S1)", "@s1_text"), ("with interactions (ST)",
                                                            "@st_text")]))
        fig.ygrid.visible = False
        self.figure = lean_all(fig)
        self.sentence = HTML("", margin=(0, 10), styles={"font-size": "12px"},
                                     name="sobol_sentence", sizing_mode="stretch_width")
        self.layout = pn.Column(pn.pane.Bokeh(fig, sizing_mode="stretch_width", min_width=270,
                                              margin=(0, 4)), self.sentence,
                                sizing_mode="stretch_width", margin=0)

    def draw(self, result) -> None:
        import html as _html

        idx = result.indices.get("peak_ft_db")
        symbols = {n: Design.param[n].spec.symbol for n in Design.param if
                   getattr(Design.param[n], "spec", None) is not None}
        text = _html.escape(result.sentence("peak_ft_db", symbols))
        if idx is None:
            self.source.data = {k: [] for k in self.source.data}
            self.sentence.object = text
            return
        names = sorted(idx, key=lambda n: idx[n]["ST"])  # largest on top
        labels = [Design.param[n].spec.symbol if n in Design.param else n for n in names]
        self.source.data = {
            "label": labels, "s1": [max(idx[n]["S1"], 0.0) for n in names],
            "st": [max(idx[n]["ST"], 0.0) for n in names], "zero": [0.0] * len(names),
            "s1_text": [f"{idx[n]['S1']:.2f} ± {idx[n]['S1_conf']:.2f}" for n in names],
            "st_text": [f"{idx[n]['ST']:.2f} ± {idx[n]['ST_conf']:.2f}" for n in names]}
        if list(self.figure.y_range.factors) != labels:
            self.figure.y_range.factors = labels
        of_yield = _html.escape(result.sentence("sound", symbols))
        self.sentence.object = (f"{text} {of_yield} <span style='color:#555'>({result.builds} "
                                "builds as built, Saltelli/Sobol via SALib; ± its bootstrap "
                                "95 %)</span>")


class SensitivityPanel(pn.viewable.Viewer):
    """The tornado chart, following the design once it rests (:class:`~app.ui.jobs.AfterRest`:
    an analysis view a drag need not pay for on every step), computed on a worker thread."""

    def __init__(self, **params):
        super().__init__(**params)
        from app.ui.jobs import AfterRest, Job

        self.view = SensitivityView()
        self.job = Job(lambda key, result: self._drawn(key, result), self._failed,
                       name="sensitivity")
        self.rest = AfterRest()
        self.tolerances: dict = {}
        self._pending = None
        self._design = None
        #: The unit system of the tolerances' labels (:meth:`set_units`).
        self.units = ENGINEERING
        self.result: Sensitivity | None = None  # the one drawn
        self.mode = pn.widgets.RadioButtonGroup(
            label="sensitivity", options=list(MODES), value=MODES[0], color="light",
            margin=(0, 4), description=(
                "as built: each part moves alone, the circuit's values fixed (what "
                "manufacturing does); re-tuned: each design input moves and the ring and its "
                "circuit are re-tuned to it (what a slider does)"))
        self.mode.param.watch(lambda event: self._design is not None
                              and self.follow(self._design), "value")
        self.layout = pn.Column(self.mode, self.view, sizing_mode="stretch_width", margin=0)
        #: The Tolerances card's spreads (name → (kind, width)): with any, the Sobol indices
        #: under them are drawn beside the tornado.
        self.spreads: dict = {}
        self.sobol: SobolView | None = None
        self.sobol_job = Job(lambda key, result: self._sobol_drawn(result), self._sobol_failed,
                             name="sobol")
        self.sobol_message = HTML("", visible=False, margin=(0, 10),
                                          styles={"font-size": "12px", "color": "#8a4b00"},
                                          name="sobol_message")
        self.layout.append(self.sobol_message)

    def _sobol_drawn(self, result) -> None:
        if self.sobol is None:
            self.sobol = SobolView()
            self.layout.append(self.sobol.layout)
        self.sobol.draw(result)
        self.sobol.layout.visible = True
        self.sobol_message.visible = False

    def _sobol_failed(self, key, exc) -> None:
        self.sobol_message.object = f"Global sensitivity: not available here ({exc})"[:160]
        self.sobol_message.visible = True

    def _follow_sobol(self, design: Design, doc) -> None:
        if not self.spreads:
            if self.sobol is not None:
                self.sobol.layout.visible = False
            self.sobol_message.visible = False
            return
        from importlib.util import find_spec

        if find_spec("SALib") is None:
            self.sobol_message.object = ("Global sensitivity (Sobol indices) under these "
                                         "spreads needs SALib: pip install 'vibring[explore]'")
            self.sobol_message.visible = True
            return
        from vibring_core.global_sensitivity import sobol_indices

        values, spreads, cls = design.inputs(), dict(self.spreads), type(design)
        key = (tuple(values.items()), tuple(sorted(spreads.items())))
        self.sobol_job.request(key, lambda: sobol_indices(cls(**values), spreads, n=SOBOL_N),
                               slow=True, doc=doc)

    def _drawn(self, key, result) -> None:
        mode = key[2]
        title = f"Sensitivity {mode}: peak FT"
        with pn.io.hold():
            if self.view.figure.title.text != title:
                self.view.figure.title.text = title
            caption = caption_html(mode)
            if self.view.caption.object != caption:
                self.view.caption.object = caption
            self.view.draw(result, self.units)
        self.result = result

    def set_units(self, units: UnitSystem) -> None:
        """Label the tolerances in ``units`` (the bars, in dB, stay)."""
        if units is self.units:
            return
        self.units = units
        if self.result is not None:
            self.view.draw(self.result, units)

    def follow(self, design: Design) -> None:
        self._design = design
        mode = self.mode.value
        key = (tuple(design.inputs().items()), tuple(sorted(self.tolerances.items())), mode,
               tuple(sorted(self.spreads.items())))
        if key in (self.job.wanted, self._pending):
            return
        self._pending = key
        values, tolerances, cls = design.inputs(), dict(self.tolerances), type(design)
        doc = pn.state.curdoc

        def run():
            # On a worker thread even on the batched path (~10 ms): inline, it held every
            # other session's update on the server's thread for as long.
            self._pending = None
            self.job.request(key, lambda: sensitivity(cls(**values), tolerances, mode),
                             slow=True, doc=doc)
            self._follow_sobol(cls(**values), doc)

        self.rest.call(doc, run)

    def _failed(self, key, exc) -> None:
        with pn.io.hold():
            self.view.figure.title.text = "Sensitivity: not available here"
            self.view.caption.object = caption_html(self.mode.value, str(exc)[:300])

    def __panel__(self):
        return self.layout
