"""One spectra plot (:class:`PlotView`, of :data:`app.ui.series.PLOTS`): its figure, its one
ColumnDataSource updated in place, its overlay lines and its y-range fitting; the styles and
the legend the five share (:mod:`app.ui.plots` lays them out)."""

from __future__ import annotations

import html

import numpy as np
from bokeh.models import ColumnDataSource, HoverTool, NoOverlap, Range1d, SaveTool, Span
from bokeh.plotting import figure

from vibring_core.study import Spectra
from vibring_core.units import ENGINEERING, UnitSystem

from app.ui import series, theme
from app.ui.figures import frozen, lean
from app.ui.named import MAX_NAMED
from app.ui.series import PlotSpec, swatch

OVERLAYS = ("p0", "p1", "p2")
REFERENCE = "ref"

#: A plot's height [px].
PLOT_HEIGHT = 265
#: How many of the plots are in the page's first paint (the others follow it: each is
#: ~25 models and its share of the browser's first layout).
FIRST_PAINT_PLOTS = 1

#: Line styles of the overlays (presets) and the pinned reference.
OVERLAY_STYLES = {name: (colour, 1.7, "solid") for name, colour in
                  zip(OVERLAYS, theme.PRESET_COLOURS)}
OVERLAY_STYLES[REFERENCE] = (theme.REFERENCE_COLOUR, 2.0, "dashed")
#: Named designs: drawn only once there is one (their renderers are built on demand).
NAMED = tuple(f"n{i}" for i in range(MAX_NAMED))
NAMED_STYLES = {name: (colour, 1.8, "dashdot") for name, colour in
                zip(NAMED, theme.NAMED_COLOURS)}
ALL_STYLES = {**OVERLAY_STYLES, **NAMED_STYLES}


def legend_html(overlays: dict[str, str], measured: bool = False) -> str:
    """One legend for all five plots: the design, the secondary lines of the plots that have
    them, the overlays shown (``name → label``; labels are escaped) and measured points."""
    entries = series.legend_entries()
    entries += [(ALL_STYLES[name], label) for name, label in overlays.items()]
    items = "".join(f'<span class="vr-key">{swatch(*style)} {html.escape(text)}</span>'
                    for style, text in entries)
    if measured:
        items += ('<span class="vr-key">○ measured ±1σ, ring tests (c, e; hover names '
                  'the test)</span>')
    return f'<div class="vr-legend">{items}</div>'


class PlotView:
    """One plot of :data:`~app.ui.series.PLOTS`: its figure, source, lines and y-range fitting."""

    #: A y range is kept while the fitted one lies inside it and spans at least this fraction
    #: of it (in decades on a log axis): small slider steps then leave the axes still (no
    #: jittering ticks, nothing sent), and a range is refitted once the lines outgrow it or
    #: shrink well inside it.
    KEEP_FRACTION = 0.85

    def __init__(self, spec: PlotSpec, x_range: Range1d, units: UnitSystem = ENGINEERING):
        self.spec = spec
        #: The unit system its lines are shown in (:meth:`set_units`).
        self.units = units
        self.log_y = spec.y_axis == "log"
        empty = np.zeros(0)
        columns = ["f", *(line.column for line in spec.lines)]  # overlays': on first use
        self.source = ColumnDataSource(data={c: empty for c in columns},
                                       name=f"source_{spec.key}")
        y_range = Range1d(1e-3, 1.0) if self.log_y else Range1d(0.0, 1.0)
        fig = figure(title=spec.title, x_axis_type="log", y_axis_type=spec.y_axis,
                     x_range=x_range, y_range=y_range, height=PLOT_HEIGHT, min_width=270,
                     sizing_mode="stretch_width", tools="pan,wheel_zoom,box_zoom,reset,save",
                     toolbar_location="right", name=f"plot_{spec.key}", min_border_left=64,
                     min_border_right=12, min_border_top=8, min_border_bottom=40,
                     output_backend="canvas")
        fig.xaxis.axis_label = "frequency f [Hz]"
        fig.yaxis.axis_label = spec.y_label(units)
        for axis in (fig.xaxis, fig.yaxis):
            # Zoomed within a decade, a log axis labels 2500, 3000, …: labels that would
            # touch are left out instead of running together ("25003000").
            axis.major_label_policy = NoOverlap(min_distance=6)
            axis.axis_label_text_font_style = "normal"
            axis.axis_label_text_font_size = "12px"
            axis.major_label_text_font_size = "11px"
        fig.title.text_font_size = "13px"
        fig.title.text_font_style = "bold"
        fig.toolbar.logo = None
        for tool in fig.select(type=SaveTool):  # a file name, not a browser prompt
            tool.filename = f"vibring-{spec.key}"
        #: (renderer, column) of every line on the source, the design's first.
        self.lines: list[tuple] = []
        for line in spec.lines:
            self._line(fig, line.column, line.style)
        self.base_renderers = list(fig.renderers)  # the design's lines
        # Overlays are built on first use (not in every page: 20 renderers a join, ~5 % of
        # its build) and join the plot when first shown, then stay, hidden by ``visible``
        # (:meth:`show_overlays`).
        self.overlay_renderers: dict = {}
        self.target_span = Span(location=800.0, dimension="height", line_dash="dashed",
                                line_color=theme.GREY, line_width=1.2)
        fig.add_layout(self.target_span)
        self.hover = HoverTool(renderers=[self.base_renderers[0]], mode="vline",
                               tooltips=self.tooltips())
        fig.add_tools(self.hover)
        self.figure = fig
        #: The tolerance band (5-95 %) of a plot whose spec declares one: built with the
        #: plot, hidden, on a source of its own, and shown or hidden by ``visible``. Adding
        #: a renderer to a live figure (or taking one away) makes BokehJS lay the whole page
        #: out again (~240 ms of the first band's 520 ms in the browser, profiled); a
        #: hidden renderer on a source that does not change costs nothing while the sliders
        #: move.
        self.band_renderer = self.band_source = None
        if spec.band is not None:
            self.band_source = ColumnDataSource(data={"f": empty, "lo": empty, "hi": empty},
                                                name=f"band_source_{spec.key}")
            self.band_renderer = lean(fig.varea(
                x="f", y1="lo", y2="hi", source=self.band_source, fill_color=theme.BLUE,
                fill_alpha=0.18, name=f"band_{spec.key}", visible=False))
            fig.renderers = [self.band_renderer] + [r for r in fig.renderers
                                                    if r is not self.band_renderer]
        self._auto_y: tuple | None = None  # the y range last set from the data
        #: Measured points (load-frame records): a source and two renderers on first use.
        self.points_source = None
        self.points_renderers: list = []
        self.points_hover = None
        self._drawn: dict = {}  # overlay name → the spectra last drawn there

    def tooltips(self) -> list[tuple[str, str]]:
        """The hover's readout of the design's line, in the plot's units."""
        return [("f", "@f{0.0} Hz"), (self.spec.primary.label,
                                      self.spec.hover_format(self.units))]

    def set_units(self, units: UnitSystem) -> None:
        """Show the lines in ``units``: the y label and hover now; the data with the next
        :meth:`update` (every column is drawn again)."""
        if units is self.units:
            return
        self.units = units
        self.figure.yaxis.axis_label = self.spec.y_label(units)
        self.hover.tooltips = self.tooltips()
        self._drawn.clear()
        if self.points_hover is not None:
            self.points_hover.tooltips = self.points_tooltips()

    def _line(self, fig, column: str, style, visible: bool = True):
        colour, width, dash = style
        r = lean(fig.line("f", column, source=self.source, visible=visible, line_color=colour,
                          line_width=width, line_dash=dash))
        self.lines.append((r, column))
        return r

    def ensure_overlay(self, name: str) -> None:
        """Build the renderer of an overlay (a preset, the reference, a named design: its
        column too) on first use."""
        if name in self.overlay_renderers:
            return
        with frozen(self.figure):
            self.source.data[name] = np.zeros(len(self.source.data["f"]), dtype=np.float32)
            self.overlay_renderers[name] = self._line(self.figure, name, ALL_STYLES[name],
                                                      visible=False)
            self.figure.renderers = [r for r in self.figure.renderers
                                     if r is not self.overlay_renderers[name]]

    def shown_columns(self) -> list[np.ndarray]:
        """The data of every visible line (and the measured points with their bars)."""
        data = self.source.data
        shown = [data[column] for r, column in self.lines if r.visible]
        if self.points_renderers and self.points_renderers[0] in self.figure.renderers:
            pts = self.points_source.data
            shown += [np.asarray(pts["lo"], float), np.asarray(pts["hi"], float)]
        return shown

    def points_tooltips(self) -> list[tuple[str, str]]:
        """The measured points' hover readout, in the plot's units."""
        n, unit = self.spec.number(self.units), self.spec.unit(self.units)
        unit = "" if unit == "-" else f" {unit}"
        return [("measured", "@test"), ("f", "@f{0.0} Hz"),
                (self.spec.primary.label, f"@y{{{n}}} ± (@lo{{{n}}} … @hi{{{n}}}){unit}")]

    def set_points(self, columns: dict | None) -> None:
        """Measured points with ±1σ bars (``f``, ``y``, ``lo``, ``hi``, ``test``, ``colour``;
        SI), built on first use and detached without any (``None`` or empty)."""
        empty = columns is None or not len(columns["f"])
        if not empty:
            columns = {**columns, **{k: self.spec.shown(np.asarray(columns[k], dtype=float),
                                                        self.units) for k in ("y", "lo", "hi")}}
        if empty:
            if self.points_renderers:
                self.figure.renderers = [r for r in self.figure.renderers
                                         if r not in self.points_renderers]
                self.fit_y()
            return
        with frozen(self.figure):
            if not self.points_renderers:
                self.points_source = ColumnDataSource(data=columns,
                                                      name=f"points_{self.spec.key}")
                bars = lean(self.figure.segment(x0="f", y0="lo", x1="f", y1="hi",
                                                source=self.points_source,
                                                line_color="colour", line_width=1.2))
                dots = lean(self.figure.scatter(x="f", y="y", source=self.points_source,
                                                size=6, marker="circle", line_color="colour",
                                                fill_color="white", line_width=1.4))
                self.points_renderers = [bars, dots]
                self.points_hover = HoverTool(renderers=[dots], tooltips=self.points_tooltips())
                self.figure.add_tools(self.points_hover)
            else:
                self.points_source.data = columns
            if self.points_renderers[0] not in self.figure.renderers:
                self.figure.renderers = list(self.figure.renderers) + self.points_renderers
        self.fit_y()

    def update(self, spectra: Spectra, columns: dict, others: dict) -> None:
        """Assign the design's ``columns`` and, where their spectra changed, the overlays'
        (``others``: overlay name → spectra or ``None``)."""
        f = spectra.frequency_hz
        data = {"f": f, **columns}
        new_grid = len(self.source.data["f"]) != f.size
        zeros = None
        for name, other in others.items():
            if name not in self.overlay_renderers:
                if other is None:
                    continue  # a named slot never used: nothing to draw or clear
                self.ensure_overlay(name)
            # Overlay columns are derived again only when their spectra change (preset, pin,
            # grid), not on every move of the design's own sliders.
            if not new_grid and self._drawn.get(name, ...) is other:
                continue
            if other is None:
                zeros = np.zeros(f.size, dtype=np.float32) if zeros is None else zeros
                data[name] = zeros
            else:
                data[name] = self.spec.shown(self.spec.primary.values(other), self.units)
            self._drawn[name] = other
        if new_grid and self.band_shown:  # a band of the old grid goes
            self.set_band(None)
        self._assign(data)
        self.fit_y()

    @property
    def band_shown(self) -> bool:
        """Whether the plot shades a tolerance band now."""
        return self.band_renderer is not None and self.band_renderer.visible

    def set_band(self, band) -> None:
        """Shade ``(low, high)`` (the plot's units, on the source's grid) or, with ``None`` or a
        band of another grid, take the shading away. A plot without a band of its own
        (``PlotSpec.band``) ignores it."""
        if self.band_renderer is None:
            return
        f = self.source.data["f"]
        if band is not None and (len(band[0]) != len(f) or len(f) == 0):
            band = None
        if band is None:
            if self.band_renderer.visible:
                self.band_renderer.visible = False
            return
        low, high = (np.asarray(b, dtype=np.float32) for b in band)
        self.band_source.data = {"f": f, "lo": low, "hi": high}
        if not self.band_renderer.visible:
            self.band_renderer.visible = True

    def show_overlays(self, names) -> None:
        """Show the overlays in ``names`` and hide the others. An overlay joins the plot the
        first time it is shown and stays, hidden by ``visible``: every change of a figure's
        ``renderers`` makes BokehJS lay the whole page out again (~90 ms a plot here,
        docs/upstream/bokehjs-renderers-relayout.md), a hidden line costs next to nothing."""
        for name in names:
            self.ensure_overlay(name)
        for name, r in self.overlay_renderers.items():
            if r.visible != (name in names):
                r.visible = name in names
        attached = set(self.figure.renderers)
        new = [self.overlay_renderers[n] for n in names
               if self.overlay_renderers[n] not in attached]
        if new:
            points = [r for r in self.points_renderers if r in attached]
            self.figure.renderers = [r for r in self.figure.renderers
                                     if r not in points] + new + points

    def fit_y(self) -> None:
        """Fit the y range to the lines shown, unless the user has zoomed or panned it (then
        only the reset tool's target moves, and a reset brings the fitting back)."""
        fitted = series.axis_range(self.shown_columns(), self.log_y)
        if fitted is None:
            return
        y = self.figure.y_range
        current = (y.start, y.end)
        # Fitting is on unless the user moved the range: it is still the one last fitted, or
        # the reset tool has just put it back on the reset target.
        auto = current in (self._auto_y or current, (y.reset_start, y.reset_end))
        target = current if auto else (y.reset_start, y.reset_end)
        if self.keeps(fitted, target, self.log_y):
            return
        if auto:
            y.update(start=fitted[0], end=fitted[1], reset_start=fitted[0], reset_end=fitted[1])
            self._auto_y = fitted
        else:
            y.update(reset_start=fitted[0], reset_end=fitted[1])

    @classmethod
    def keeps(cls, fitted, shown, log: bool) -> bool:
        """Whether the range ``shown`` still serves data fitted by ``fitted``."""
        if None in shown or not shown[0] < shown[1]:
            return False
        lo, hi, s_lo, s_hi = (*fitted, *shown)
        if log:
            if min(lo, s_lo) <= 0.0:
                return False
            lo, hi, s_lo, s_hi = (np.log10(v) for v in (lo, hi, s_lo, s_hi))
        return s_lo <= lo and hi <= s_hi and (hi - lo) >= cls.KEEP_FRACTION * (s_hi - s_lo)

    def _assign(self, data: dict) -> None:
        """Send only the columns that changed, as float32 (display precision, half the bytes).

        A slider move usually changes the design's own columns; the grid, the overlays and the
        pinned reference stay, and are not sent again.
        """
        data = {k: np.asarray(v, dtype=np.float32) for k, v in data.items()}
        old = self.source.data
        if len(old["f"]) != len(data["f"]):  # a new grid: every column is new
            self.source.data = data
            return
        changed = {k: v for k, v in data.items() if not np.array_equal(old[k], v)}
        if changed:
            self.source.data.update(changed)
