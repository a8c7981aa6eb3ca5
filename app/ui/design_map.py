"""The design map: a heat map of one metric over two design inputs around the current design,
with the failing region shaded, the warning region outlined, this design and the pinned and
named designs marked; a click moves the design there.

One figure, built once; its sources are updated in place when the map or a marker changes.
"""

from __future__ import annotations

import html
from types import SimpleNamespace

import numpy as np
import panel as pn
from bokeh.events import Tap
from bokeh.models import (BasicTicker, ColorBar, ColumnDataSource, CustomJSHover, FixedTicker,
                          HoverTool, LinearColorMapper, Range1d, SaveTool)
from bokeh.palettes import Viridis256
from bokeh.plotting import figure

from vibring_core.checks import TITLES as CHECK_TITLES
from vibring_core.design import Design

from app.ui import theme
from app.ui.cards import lazy_card
from app.ui.figures import lean_all
from app.ui.map_cells import netcdf_bytes, outline, runs
from app.ui.widgets import LiveHTML, message_line, say
from app.ui.map_settings import (VERDICT_LABELS, WARN_CODE, MapData, MapSettings, axis_label,
                              metric_label, metric_unit)
from vibring_core.units import ENGINEERING, UnitSystem

#: Verdict colours on the map: sound, with warnings, not sound.
VERDICT_PALETTE = ("#9BD3B5", "#F5C96B", "#E8897C")
#: The edge of cells where a check warns (dotted inside), and the hatching of cells where a
#: check fails: over the metric's own colour, which stays readable.
WARN_COLOUR = theme.ORANGE
FAIL_HATCH = theme.BLACK
#: Cells a side of the map shown while the design moves, and how long it must rest [ms]
#: before the full map (:data:`~app.ui.map_settings.RESOLUTION`) replaces it.
PREVIEW_RESOLUTION = 24
REFINE_MS = 250
#: The colour scale is kept while the map's values span at least this share of it.
KEEP_FRACTION = 0.9


def range_label(axis: str, name: str, units: UnitSystem = ENGINEERING) -> str:
    """``Map x range (LOW:HIGH, N/µm)``: a range box's label, in the axis' unit."""
    unit = Design.param[name].spec.unit_in(units)
    return f"Map {axis} range (LOW:HIGH{'' if unit == '-' else ', ' + unit})"


def _number(span, factor: float) -> str:
    """The hover's number format of an axis spanning ``span`` [SI] shown in units of
    ``factor``: fixed decimals, or exponent form where the shown values are very small or
    large (C in F: 1.600e-6, not 0.00000)."""
    top = max(abs(v) for v in span) / factor
    return "0.000[00]" if 1e-2 <= top < 1e5 else "0.000e"


class DesignMapView(pn.viewable.Viewer):
    """The map's figure and caption. ``on_pick(x, y)`` [SI] is called on a click."""

    def __init__(self, settings: MapSettings, on_pick, **params):
        super().__init__(**params)
        self.settings = settings
        self._on_pick = on_pick
        self.image_source = ColumnDataSource(
            data={"image": [np.zeros((1, 1), dtype=np.float32)],
                  "why": [np.full((1, 1), -1, dtype=np.float32)], "x": [0.0], "y": [0.0],
                  "dw": [1.0], "dh": [1.0]}, name="source_map")
        # Warning cells: dotted over the metric's own colour (a veil changed the colour: a
        # 14.1 dB design read as a pale mauve off the colour bar, issue 28 #2).
        self.warn_source = ColumnDataSource(data={k: [] for k in ("left", "right", "bottom",
                                                                  "top")},
                                            name="source_map_warn_cells")
        self.outline_source = ColumnDataSource(data={k: np.zeros(0) for k in
                                                     ("x0", "y0", "x1", "y1")},
                                               name="source_map_warn")
        self.fail_source = ColumnDataSource(data={k: [] for k in ("left", "right", "bottom",
                                                                  "top")},
                                            name="source_map_fail_cells")
        self.design_source = ColumnDataSource(data={"x": [], "y": []}, name="source_map_design")
        self.others_source = ColumnDataSource(data={"x": [], "y": [], "label": []},
                                              name="source_map_others")
        self.mapper = LinearColorMapper(palette=Viridis256, low=0.0, high=1.0,
                                        nan_color=(0, 0, 0, 0))
        fig = figure(height=250, min_width=270, sizing_mode="stretch_width",
                     x_range=Range1d(0, 1), y_range=Range1d(0, 1),
                     tools="reset,save", toolbar_location="right", name="plot_map",
                     min_border_left=64, min_border_right=8, min_border_top=8,
                     min_border_bottom=40, output_backend="canvas",
                     title="Design map")
        fig.title.text_font_size = "13px"
        fig.title.text_font_style = "bold"
        fig.toolbar.logo = None
        for tool in fig.select(type=SaveTool):
            tool.filename = "vibring-map"
        for axis in (fig.xaxis, fig.yaxis):
            axis.axis_label_text_font_style = "normal"
            axis.axis_label_text_font_size = "12px"
            axis.major_label_text_font_size = "11px"
        fig.grid.visible = False
        self.image = fig.image(image="image", x="x", y="y", dw="dw", dh="dh",
                               source=self.image_source, color_mapper=self.mapper)
        fig.quad(left="left", right="right", bottom="bottom", top="top",
                 source=self.warn_source, fill_alpha=0.0, line_alpha=0.0, hatch_pattern=".",
                 hatch_color="white", hatch_alpha=0.7, hatch_scale=6, hatch_weight=1.0)
        fig.quad(left="left", right="right", bottom="bottom", top="top",
                 source=self.fail_source, fill_alpha=0.0, line_alpha=0.0,
                 hatch_pattern="/", hatch_color=FAIL_HATCH, hatch_alpha=0.65, hatch_scale=8,
                 hatch_weight=1.2)
        fig.segment(x0="x0", y0="y0", x1="x1", y1="y1", source=self.outline_source,
                    line_color=WARN_COLOUR, line_width=2.0)
        fig.scatter("x", "y", source=self.others_source, size=8, marker="diamond",
                    fill_color="white", line_color=theme.BLACK, line_width=1.2)
        fig.text("x", "y", text="label", source=self.others_source, text_font_size="10px",
                 x_offset=6, y_offset=-4, text_color=theme.BLACK)
        fig.scatter("x", "y", source=self.design_source, size=13, marker="circle_cross",
                    fill_color="white", line_color=theme.BLACK, line_width=2.0,
                    name="map_design", level="overlay")
        # The check that fails or warns in a cell, by name (its code's text, in the page).
        self.why_format = CustomJSHover(args={"names": [], "warn": WARN_CODE}, code=(
            "const c = Math.round(value); if (!(c >= 0)) return 'every check passes'; "
            "return c >= warn ? 'warns: ' + names[c - warn] : 'fails: ' + names[c]"))
        self.hover = HoverTool(renderers=[self.image], tooltips=[("x", "$x"), ("y", "$y"),
                                                                  ("value", "@image")],
                               formatters={"@why": self.why_format})
        fig.add_tools(self.hover)
        self.colour_bar = self._new_colour_bar(verdict=False)
        fig.add_layout(self.colour_bar, "right")
        fig.on_event(Tap, self._tapped)
        self.figure = lean_all(fig)
        # A fixed height: a new caption never moves the page's layout. While a map computes
        # its progress bar is in the caption (an HTML <progress>: no bar drawn over the text,
        # no model of its own), which says what is coming instead of the last map's note.
        self.caption = LiveHTML("", name="map_caption", margin=(0, 10), height=64,
                                sizing_mode="stretch_width",
                                styles={"font-size": "12px", "color": "#444"})
        self.layout = pn.Column(pn.pane.Bokeh(fig, sizing_mode="stretch_width",
                                               min_width=270, margin=(0, 4)),
                                 self.caption, sizing_mode="stretch_width",
                                 margin=0, name="design_map")
        self.busy = False
        #: What the map being computed is (" for the resonant shunt (optimal)"), for the caption.
        self.pending = ""
        self._caption_shown = ""  # the last full map's caption
        self._axes_shown = None
        self._metric_shown = None
        self._metric_shown_units = None
        #: The unit system the map is shown in (:meth:`set_units`).
        self.units = ENGINEERING
        self.full_resolution = 0  # the resolution of the design's full map (set by DesignMap)
        self.data: MapData | None = None

    # -- drawing ----------------------------------------------------------------------
    def _factor(self, name: str) -> float:
        return Design.param[name].spec.size_in(self.units)

    def set_units(self, units: UnitSystem) -> None:
        """Show the map in ``units`` (axes, metric, hover): the last map is drawn again."""
        if units is self.units:
            return
        self.units = units
        self._axes_shown = self._metric_shown_units = None
        if self.data is not None:
            data, self.data = self.data, None
            self.draw(data)

    def draw(self, data: MapData) -> None:
        """Show a computed map (call under ``pn.io.hold``), in :attr:`units`."""
        s = self.settings
        fx, fy = self._factor(s.x), self._factor(s.y)
        xs, ys = data.x / fx, data.y / fy
        nx, ny = xs.size, ys.size
        dx = (xs[-1] - xs[0]) / (nx - 1)
        dy = (ys[-1] - ys[0]) / (ny - 1)
        frame = dict(x=[xs[0] - dx / 2], y=[ys[0] - dy / 2], dw=[dx * nx], dh=[dy * ny])
        image = [(data.values / metric_unit(data.metric, self.units)[1]).astype(np.float32)]
        # "final" once the map is the full one (tests and snapshots wait for it)
        tags = ["preview"] if data.values.shape[0] < self.full_resolution else ["final"]
        if self.image_source.tags != tags:
            self.image_source.tags = tags
        why = [(data.why if data.why is not None else np.full(data.values.shape, -1)
                ).astype(np.float32)]
        names = [CHECK_TITLES.get(c, c) for c in data.checks]
        if list(self.why_format.args["names"]) != names:
            self.why_format.args = {"names": names, "warn": WARN_CODE}
        if {k: list(self.image_source.data[k]) for k in frame} == frame:
            self.image_source.data.update(image=image, why=why)  # the same cells: values
        else:
            self.image_source.data = {"image": image, "why": why, **frame}
        old = self.data
        # The regions are sent again only when they changed (a small step of β usually moves
        # the metric's colours, not where the checks pass).
        if (old is None or not np.array_equal(old.verdict, data.verdict)
                or not (np.array_equal(old.x, data.x) and np.array_equal(old.y, data.y))):
            self.warn_source.data = runs(data.verdict == 1, xs, ys)
            self.fail_source.data = runs(data.verdict == 2, xs, ys)
            self.outline_source.data = outline(data.verdict >= 1, xs, ys)
        axes = (s.x, s.y, tuple(s.x_range), tuple(s.y_range))
        if axes != self._axes_shown:
            self.figure.x_range.update(start=xs[0] - dx / 2, end=xs[-1] + dx / 2)
            self.figure.y_range.update(start=ys[0] - dy / 2, end=ys[-1] + dy / 2)
            self.figure.xaxis.axis_label = axis_label(s.x, self.units)
            self.figure.yaxis.axis_label = axis_label(s.y, self.units)
            self._axes_shown = axes
            self._metric_shown_units = None  # the hover names the axes
        self._colour(data)
        self.data = data
        caption = (
            f"<b>{np.mean(data.verdict == 0):.0%}</b> sound · "
            f"<b>{np.mean(data.verdict == 1):.0%}</b> warnings (dotted, "
            f"<span style='color:{WARN_COLOUR}'>■</span> edge) · "
            f"<b>{np.mean(data.verdict == 2):.0%}</b> not sound (hatched) · "
            f"{html.escape(data.note)} · click: move the design there")
        # The caption follows the full map only (a preview's would flicker at every step).
        if tags == ["final"]:
            self._caption_shown = caption
            if self.caption.object != caption:
                self.caption.object = caption
            if self.image.glyph.global_alpha != 1.0:
                self.image.glyph.global_alpha = 1.0

    def _new_colour_bar(self, verdict: bool) -> ColorBar:
        """A colour bar for the verdict's three words or for a metric's numbers. A new one
        on each switch, not the same one re-ticked: BokehJS kept drawing the old ticks'
        words (or none) after a ticker and its label overrides changed (issue 28 #1)."""
        ticks = dict(ticker=FixedTicker(ticks=[0, 1, 2]),
                     major_label_overrides={i: t for i, t in enumerate(VERDICT_LABELS)}
                     ) if verdict else dict(ticker=BasicTicker())
        title = self.colour_bar.title if getattr(self, "colour_bar", None) else ""
        return ColorBar(color_mapper=self.mapper, width=10, title=title,
                        title_text_font_size="11px", title_text_font_style="normal",
                        major_label_text_font_size="10px", padding=4, **ticks)

    def _swap_colour_bar(self, verdict: bool) -> None:
        new = self._new_colour_bar(verdict)
        self.figure.right = [new if r is self.colour_bar else r for r in self.figure.right]
        self.colour_bar = new

    def _colour(self, data: MapData) -> None:
        if data.metric == "verdict":
            if self._metric_shown != "verdict":
                self.mapper.update(palette=list(VERDICT_PALETTE), low=-0.5, high=2.5)
                self._swap_colour_bar(verdict=True)
        else:
            if self._metric_shown in (None, "verdict"):
                self.mapper.palette = list(Viridis256)
                if self._metric_shown == "verdict":
                    self._swap_colour_bar(verdict=False)
            shown = data.values / metric_unit(data.metric, self.units)[1]
            finite = shown[np.isfinite(shown)]
            low, high = (float(finite.min()), float(finite.max())) if finite.size else (0, 1)
            if not high > low:
                low, high = low - 0.5, high + 0.5
            # The colour scale stays while the values fill most of it (a small step leaves
            # the colour bar still: nothing to send, nothing to lay out again).
            old_low, old_high = self.mapper.low, self.mapper.high
            keep = (self._metric_shown == data.metric and old_low <= low and high <= old_high
                    and (high - low) >= KEEP_FRACTION * (old_high - old_low))
            if not keep:
                self.mapper.update(low=low, high=high)
        if (self._metric_shown, self._metric_shown_units) != (data.metric, self.units):
            s = self.settings
            self.colour_bar.title = metric_label(data.metric, self.units)
            self.hover.tooltips = [
                (axis_label(s.x, self.units), f"$x{{{_number(s.x_range, self._factor(s.x))}}}"),
                (axis_label(s.y, self.units), f"$y{{{_number(s.y_range, self._factor(s.y))}}}"),
                (metric_label(data.metric, self.units), "@image{0.00[00]}"),
                ("checks", "@why{custom}")]
            self._metric_shown, self._metric_shown_units = data.metric, self.units

    def mark(self, design: Design, others: dict[str, Design]) -> None:
        """Move the markers: this design, and the pinned and named ones (``label → design``)."""
        s = self.settings
        fx, fy = self._factor(s.x), self._factor(s.y)

        def inside(d):
            x, y = getattr(d, s.x), getattr(d, s.y)
            if x is None or y is None:
                return None
            if s.x_range[0] <= x <= s.x_range[1] and s.y_range[0] <= y <= s.y_range[1]:
                return x / fx, y / fy
            return None

        here = inside(design)
        data = {"x": [here[0]], "y": [here[1]]} if here else {"x": [], "y": []}
        if dict(self.design_source.data) != data:
            self.design_source.data = data
        points = [(label, inside(d)) for label, d in others.items()]
        points = [(label, p) for label, p in points if p is not None]
        data = {"x": [p[0] for _, p in points], "y": [p[1] for _, p in points],
                "label": [label for label, _ in points]}
        if dict(self.others_source.data) != data:
            self.others_source.data = data

    def set_busy(self, busy: bool) -> None:
        """While a map computes (past :data:`~app.ui.jobs.BUSY_AFTER_MS`): the caption says
        what is coming, with a progress bar, and the cells shown, the last map's, are dimmed
        (issue 28 #8: the caption said "(resonant, optimal)" while the −C_n map computed)."""
        if busy == self.busy:
            return
        self.busy = busy
        with pn.io.hold():
            if busy:
                self.image.glyph.global_alpha = 0.35
                self.caption.object = (
                    '<progress class="vr-map-progress" aria-label="computing the map" '
                    'style="width:60px;height:8px;vertical-align:middle"></progress>'
                    f" Computing the map{html.escape(self.pending)}… the cells "
                    "shown (dimmed) are the last map's.")
            else:  # drawn meanwhile (a new caption), or superseded or failed: say so
                self.image.glyph.global_alpha = 1.0
                if self.caption.object.startswith('<progress class="vr-map-progress"'):
                    self.caption.object = self._caption_shown

    def _tapped(self, event) -> None:
        s = self.settings
        if event.x is None or event.y is None:
            return
        self._on_pick(event.x * self._factor(s.x), event.y * self._factor(s.y))

    def __panel__(self):
        return self.layout


class DesignMap(pn.viewable.Viewer):
    """The map component: its settings card for the sidebar, the view, and the work that
    keeps it following the design (:class:`~app.ui.jobs.Job`: the batched map at the next tick,
    a design-by-design map on a worker thread with a progress bar)."""

    def __init__(self, on_pick, settings: MapSettings | None = None, **params):
        super().__init__(**params)
        from app.ui.jobs import Job
        from app.ui.map_settings import AXES, METRICS, range_text

        self.settings = settings or MapSettings()
        self.view = DesignMapView(self.settings, on_pick)
        self.job = Job(self._computed, self._failed, self.view.set_busy, name="map")
        s = self.settings
        row = dict(sizing_mode="stretch_width", margin=(2, 8))
        axes = {axis_label(n).split(" [")[0] + f" ({n})": n for n in AXES}
        self.widgets = {
            "shown": pn.widgets.Checkbox(label="Show the design map", value=s.shown, **row),
            "x": pn.widgets.Select(label="Map x axis", options=axes, value=s.x, **row),
            "y": pn.widgets.Select(label="Map y axis", options=axes, value=s.y, **row),
            "metric": pn.widgets.Select(label="Map metric", options={
                metric_label(k, s.units): k for k in METRICS}, value=s.metric, **row),
            "x_range": pn.widgets.TextInput(label=range_label("x", s.x, s.units),
                                            value=range_text(s.x, s.x_range, s.units), **row),
            "y_range": pn.widgets.TextInput(label=range_label("y", s.y, s.units),
                                            value=range_text(s.y, s.y_range, s.units), **row),
        }
        self.message = message_line(name="map_message")
        for name, w in self.widgets.items():
            w.param.watch(lambda event, name=name: self._widget(name, event.new), "value")
        self.card = lazy_card("Design map", [*self.widgets.values(), self.message,
                                             *self._downloads()])
        self._design = None
        self._others: dict = {}
        from app.ui.jobs import AfterRest

        self._rest = AfterRest(REFINE_MS)
        self._refining = None  # the key whose full map waits for the design to rest

    # -- the map out of the page --------------------------------------------------------
    def _downloads(self) -> list:
        """The shown map's sweep as CSV or netCDF: the file ``vibring sweep`` writes for the
        map's two axes (``LOW:HIGH:N`` each) around this design, every metric and check
        status of every cell (netCDF with CF attributes; it needs xarray)."""
        import importlib.util

        row = dict(sizing_mode="stretch_width", margin=(2, 8), color="light", embed=False)
        csv = pn.widgets.FileDownload(callback=self._map_csv, filename="vibring-map.csv",
                                      label="Download the map (CSV)", **row)
        has_xarray = importlib.util.find_spec("xarray") is not None
        nc = pn.widgets.FileDownload(
            callback=self._map_netcdf, filename="vibring-map.nc",
            label="Download the map (netCDF)" if has_xarray else
            "Download the map (netCDF: needs xarray, pip install 'vibring[batch]')",
            disabled=not has_xarray, **row)
        return [csv, nc]

    def _map_sweep(self):
        from app.ui.map_settings import map_sweep

        return map_sweep(self._design, self.settings)

    def _map_csv(self):
        import io

        buf = io.StringIO()
        self._map_sweep().to_csv(buf)
        buf.seek(0)
        return buf

    def _map_netcdf(self):
        import io

        return io.BytesIO(netcdf_bytes(self._map_sweep().to_xarray()))

    # -- settings ---------------------------------------------------------------------
    def _widget(self, name: str, value) -> None:
        if name == "shown":
            self.settings.shown = bool(value)
            self.view.layout.visible = bool(value)
            self._refresh()
            return
        errors = self.settings.change(**{name: value})
        self.show_settings(errors)
        if not errors:
            self._refresh()

    def show_settings(self, errors: dict | None = None, keep_message: bool = False) -> None:
        """Write the settings into the widgets (a new axis brings its range) and say what was
        refused (``keep_message``: what was said stays, as when only the units change)."""
        from app.ui.map_settings import range_text

        s = self.settings
        with pn.io.hold():
            for axis, name in (("x", s.x), ("y", s.y)):
                label = range_label(axis, name, s.units)
                if self.widgets[f"{axis}_range"].label != label:
                    self.widgets[f"{axis}_range"].label = label
            for name, value in (("x", s.x), ("y", s.y), ("metric", s.metric),
                                ("x_range", range_text(s.x, s.x_range, s.units)),
                                ("y_range", range_text(s.y, s.y_range, s.units)),
                                ("shown", s.shown)):
                if name in (errors or {}):
                    continue
                if self.widgets[name].value != value:
                    self.widgets[name].value = value
            if not keep_message:
                say(self.message, " ⚠ ".join((errors or {}).values()))
        self.view.layout.visible = s.shown

    def set_units(self, units: UnitSystem) -> None:
        """Speak ``units``: the range boxes (their labels and texts), the metric names, the
        map (call under ``pn.io.hold``)."""
        from app.ui.map_settings import METRICS

        if units is self.settings.units:
            return
        self.settings.units = units
        self.widgets["metric"].options = {metric_label(k, units): k for k in METRICS}
        self.show_settings(keep_message=True)  # a link's refused value is still said
        self.view.set_units(units)

    def _refresh(self) -> None:
        if self._design is not None:
            self.follow(self._design, self._others)

    # -- following the design ---------------------------------------------------------
    def follow(self, design: Design, others: dict[str, Design]) -> None:
        """Move the markers now; recompute the map when anything but its two axes changed."""
        from app.ui.map_settings import compute_map, is_report_circuit, map_key, resolution

        self._design, self._others = design, others
        if not self.settings.shown:
            return
        self.view.mark(design, others)
        s = self.settings
        key = map_key(design, s)  # (the map's own cache has the same)
        if key in (self.job.wanted, self.job.done_key, self._refining):
            return  # shown, being computed, or its refinement is on its way
        # Plain values to the worker (it builds its own Design): the session's thread only
        # reads the inputs.
        values = design.inputs()
        settings = SimpleNamespace(x=s.x, y=s.y, metric=s.metric, x_range=tuple(s.x_range),
                                   y_range=tuple(s.y_range))
        cls = type(design)
        doc = pn.state.curdoc
        live = doc is not None and doc.session_context is not None
        previewed = is_report_circuit(design)
        self.view.full_resolution = resolution(design)
        self.view.pending = (f" for the {design.shunt.replace('_', '-')} shunt "
                             f"({design.shunt_tuning})")
        if not live or self.view.data is None:
            # No session, or the page's first map: at once, with the page (no worker thread
            # racing the session's start).
            self.job.request(key, lambda: compute_map(cls(**values), settings), inline=True,
                             doc=doc)
            return
        if not previewed:  # other circuits (~0.3 s): a worker thread, with progress
            self.job.request(key, lambda: compute_map(cls(**values), settings), slow=True,
                             doc=doc)
            return
        # While the design moves: a 24×24 preview on the batched path (~4 ms), sent with the
        # plots' update in the same patch and paint; once it rests for REFINE_MS, the 64×64
        # map from a worker thread.
        self.job.request(("preview", key),
                         lambda: compute_map(cls(**values), settings, n=PREVIEW_RESOLUTION),
                         inline=True, doc=doc)
        self._refine_later(doc, key, lambda: compute_map(cls(**values), settings))

    def _refine_later(self, doc, key, fn) -> None:
        self._refining = key

        def refine():
            if self._refining == key:
                self._refining = None
                self.job.request(key, fn, slow=True, doc=doc)

        self._rest.call(doc, refine)

    def _computed(self, key, data: MapData) -> None:
        with pn.io.hold():
            self.view.draw(data)
            if self._design is not None:
                self.view.mark(self._design, self._others)

    def _failed(self, key, exc: ValueError) -> None:
        self.view.caption.object = "⚠ The map cannot be computed here: " + html.escape(
            str(exc), quote=False)

    def __panel__(self):
        return self.view
