"""The "Trade-off front" card: the designs no other beats on two objectives at once, every
check passing (:func:`vibring_core.front.front`), as points to hover and click.

Each point is a design over the free inputs (κ, α, β by default); hover gives its inputs and
objectives; a click loads it. The current design is drawn against the front (a cross). The
front is computed on a worker thread once asked for, and again when an input it holds fixed
moves (after the design rests), not when a free one moves (the front is the same).
"""

from __future__ import annotations

import html

import numpy as np
import panel as pn
from bokeh.events import Tap
from bokeh.models import ColumnDataSource, HoverTool
from bokeh.plotting import figure

from vibring_core import Design
from vibring_core.front import FRONT_OBJECTIVES, front

from app.ui import theme
from app.ui.cards import lazy_card
from app.ui.figures import lean_all
from app.ui.jobs import AfterRest, Job
from app.ui.map_settings import AXES, axis_label
from vibring_core.units import ENGINEERING, FRACTION, UnitSystem
from app.ui.widgets import HTML, message_line, say

#: The page's front: Sobol points of the first sample (then three rounds around the front).
PAGE_POINTS = 4096
#: Objective → (label, SI unit; ``FRACTION``: a fraction).
SHOWN = {"peak_ft_db": ("peak FT", "dB"), "ft_reduction_db": ("FT reduction", "dB"),
         "peak_power_mean_w": ("peak mean power", "W"),
         "frequency_shift": ("frequency shift", FRACTION)}


def shown_unit(name: str, units: UnitSystem = ENGINEERING) -> tuple[str, float]:
    """A front objective's shown unit in ``units`` and the SI value of one."""
    unit = SHOWN[name][1]
    return units.unit(unit), units.size(unit)
DEFAULT_FREE = Design.optimiser_free()  # (Spec.optimiser_frees)


def current_value(spectra, name: str) -> float | None:
    """The design on screen's value of a front objective (as :func:`front` computes it)."""
    m = spectra.summary
    if name == "frequency_shift":
        target = spectra.derived.f_n_target_hz
        return abs(m.peak_ft_frequency_hz - target) / target
    value = getattr(m, name)
    return None if value is None else float(value)


class FrontCard(pn.viewable.Viewer):
    """The sidebar card. ``on_pick(values)`` loads a front design's free inputs."""

    def __init__(self, on_pick, **params):
        super().__init__(**params)
        self._on_pick = on_pick
        row = dict(sizing_mode="stretch_width", margin=(2, 8))
        options = {SHOWN[k][0]: k for k in FRONT_OBJECTIVES}
        self.x = pn.widgets.Select(label="Along", options=options, value="peak_ft_db", **row)
        self.y = pn.widgets.Select(label="Against", options=options,
                                   value="peak_power_mean_w", **row)
        self.free = pn.widgets.MultiChoice(
            label="Free inputs", value=list(DEFAULT_FREE),
            options={axis_label(n).split(" [")[0] + f" ({n})": n for n in AXES}, **row)
        self.run_button = pn.widgets.Button(label="Compute the front", color="primary", **row)
        self.progress = pn.indicators.Progress(active=True, value=-1, visible=False, height=6,
                                               sizing_mode="stretch_width", margin=(2, 10))
        self.message = message_line(name="front_message")
        self.caption = HTML("", margin=(0, 10), styles={"font-size": "12px"},
                                    name="front_caption", sizing_mode="stretch_width")
        self.source = ColumnDataSource(data={"x": [], "y": [], "text": []},
                                       name="source_front")
        self.current = ColumnDataSource(data={"x": [], "y": []}, name="source_front_design")
        fig = figure(height=260, min_width=260, sizing_mode="stretch_width",
                     tools="pan,wheel_zoom,reset,save", toolbar_location="above",
                     name="plot_front", output_backend="canvas", min_border_left=56,
                     title="Trade-off front (every check passing)")
        fig.title.text_font_size = "12px"
        fig.toolbar.logo = None
        dots = fig.scatter("x", "y", source=self.source, size=5, color=theme.BLUE, alpha=0.8)
        fig.scatter("x", "y", source=self.current, size=12, marker="x", line_width=2.5,
                    color=theme.VERMILLION)
        fig.add_tools(HoverTool(renderers=[dots], tooltips="@text{safe}"))
        fig.on_event(Tap, self._tapped)
        self.figure = lean_all(fig)
        self.pane = pn.pane.Bokeh(fig, sizing_mode="stretch_width", margin=(0, 4))
        self.job = Job(self._computed, self._failed, self._busy, name="front")
        self.rest = AfterRest()
        self.result = None
        #: The unit system the front is drawn in (:meth:`set_units`).
        self.units = ENGINEERING
        self._design: Design | None = None
        self._spectra = None
        self._asked = False
        self.run_button.on_click(lambda event: self.run())
        for w in (self.x, self.y, self.free):
            w.param.watch(lambda event: self._asked and self.run(), "value")
        self.card = lazy_card("Trade-off front", [
            HTML("The designs no other beats on both objectives, every check passing "
                         "(hover: a design; click: load it; ✕ this design).", margin=(0, 10),
                         styles={"font-size": "12px", "color": "#444"}),
            self.x, self.y, self.free, self.run_button, self.progress, self.message,
            self.pane, self.caption])

    # -- following the design ------------------------------------------------------------
    def follow(self, design: Design, spectra) -> None:
        """The design moved: mark it; recompute the front when an input it holds fixed
        moved (once a front was asked for)."""
        self._design, self._spectra = design, spectra
        self._mark()
        if self._asked:
            doc = pn.state.curdoc
            self.rest.call(doc, lambda: self.run(quiet=True))

    def _key(self, design: Design, free, objectives) -> tuple:
        fixed = tuple((k, v) for k, v in design.inputs().items() if k not in free)
        return fixed, tuple(free), tuple(objectives)

    def run(self, quiet: bool = False) -> None:
        design = self._design
        if design is None:
            return
        objectives = (self.x.value, self.y.value)
        free = tuple(self.free.value or ())
        if objectives[0] == objectives[1]:
            self._say("choose two different objectives")
            return
        if not free:
            self._say("free inputs: choose at least one (e.g. κ, α, β)")
            return
        self._asked = True
        self._say(None)
        frozen = design.copy()
        self.job.request(self._key(design, free, objectives),
                         lambda: front(frozen, free=free, objectives=objectives,
                                       n=PAGE_POINTS),
                         slow=True, doc=pn.state.curdoc)

    # -- drawing ---------------------------------------------------------------------------
    def set_units(self, units: UnitSystem) -> None:
        """Draw the front in ``units`` (the last one again)."""
        if units is self.units:
            return
        self.units = units
        if self.result is not None:
            self._computed(None, self.result)

    def _computed(self, key, result) -> None:
        self.result = result
        ox, oy = result.objectives
        (ux, sx), (uy, sy) = shown_unit(ox, self.units), shown_unit(oy, self.units)
        texts = []
        for i in range(len(result)):
            inputs = "<br>".join(
                f"{html.escape(Design.param[n].spec.symbol)} = "
                f"{html.escape(self.units.text(v[i], Design.param[n].spec.unit))}"
                for n, v in result.inputs.items())
            texts.append(f"{inputs}<br>{SHOWN[ox][0]}: {result.values[ox][i] / sx:.4g} "
                         f"{ux}<br>{SHOWN[oy][0]}: {result.values[oy][i] / sy:.4g} "
                         f"{uy}<br>verdict: every check passes")
        self.source.data = {"x": result.values[ox] / sx, "y": result.values[oy] / sy,
                            "text": texts}
        self.figure.xaxis.axis_label = f"{SHOWN[ox][0]} [{ux}]"
        self.figure.yaxis.axis_label = f"{SHOWN[oy][0]} [{uy}]"
        self.caption.object = (f"{len(result)} designs on the front, of {result.evaluations} "
                               f"evaluated ({result.feasible} passing every check), over "
                               f"{', '.join(Design.param[n].spec.symbol for n in result.free)}"
                               "; the others as set.")
        self._mark()

    def _mark(self) -> None:
        if self.result is None or self._spectra is None:
            return
        ox, oy = self.result.objectives
        x, y = current_value(self._spectra, ox), current_value(self._spectra, oy)
        if x is None or y is None:
            self.current.data = {"x": [], "y": []}
            return
        self.current.data = {"x": [x / shown_unit(ox, self.units)[1]],
                             "y": [y / shown_unit(oy, self.units)[1]]}

    def _tapped(self, event) -> None:
        if self.result is None or event.x is None or event.y is None:
            return
        self.pick_nearest(event.x, event.y)

    def pick_nearest(self, x: float, y: float) -> None:
        """Load the front design nearest ``(x, y)`` (as drawn, each axis scaled by its
        span)."""
        data = self.source.data
        xs, ys = np.asarray(data["x"], float), np.asarray(data["y"], float)
        if xs.size == 0:
            return
        sx, sy = max(np.ptp(xs), 1e-12), max(np.ptp(ys), 1e-12)
        i = int(np.argmin(((xs - x) / sx) ** 2 + ((ys - y) / sy) ** 2))
        self._on_pick({n: float(v[i]) for n, v in self.result.inputs.items()})

    def _say(self, message: str | None) -> None:
        say(self.message, message)

    def _failed(self, key, exc) -> None:
        self._say(str(exc))

    def _busy(self, busy: bool) -> None:
        self.progress.visible = busy

    def __panel__(self):
        return self.card
