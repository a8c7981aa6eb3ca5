"""The five spectra plots (report Figs 37-40), drawn from :data:`app.ui.series.PLOTS`: one
ColumnDataSource each, updated in place."""

from __future__ import annotations

import html

import numpy as np
import panel as pn
from bokeh.models import (ColumnDataSource, HoverTool, Label, NoOverlap, Range1d, SaveTool,
                          Span)
from bokeh.plotting import figure

from vibring_core.study import Spectra
from vibring_core.units import ENGINEERING, UnitSystem

from app.ui import series, theme
from app.ui.figures import frozen, lean
from app.ui.named import MAX_NAMED
from app.ui.series import PlotSpec, swatch
from app.ui.widgets import HTML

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


#: Height [px] the cell beside the first plot keeps before its content comes: the design
#: map's (its figure and caption), so nothing moves when it does.
BESIDE_MIN_HEIGHT = 314


class SpectraPlots(pn.viewable.Viewer):
    """Five linked log-frequency plots with hover, target-frequency marker and overlays."""

    def __init__(self, extra=None, beside=None, units: UnitSystem = ENGINEERING,
                 defer: bool = False, **params):
        """``defer``: only the first :data:`FIRST_PAINT_PLOTS` plots are built now, the others
        by :meth:`build_views` (a live page's, after its first paint)."""
        super().__init__(**params)
        #: The unit system the plots show (:meth:`set_units`).
        self.units = units
        #: The tolerance run whose bands are shaded (``None``: none).
        self.bands_of = None
        self._points = None  # the measured points shown (SI)
        self.x_range = Range1d(10.0, 10_000.0)
        self._last = None  # the last update's arguments, for the plots built after it
        # One HTML legend above the plots, not a Bokeh legend in each: BokehJS measures a
        # legend's DOM box on every paint, ~14 ms of browser time per slider step for five.
        self.legend = HTML(legend_html({}), sizing_mode="stretch_width",
                                   margin=(0, 10), stylesheets=[theme.CSS], name="legend")
        self._shown_overlays: tuple | None = None
        # The canvases have no text: a visually hidden description of each plot.
        self.captions = HTML(self.captions_html(), height=0, margin=0,
                                     name="plot_descriptions",
                                     stylesheets=[theme.SCREEN_READER_ONLY_CSS])
        eta = dict(line_dash="dashed", line_width=1.2, dimension="width")
        self.eta_max_span = Span(location=0.0, line_color=theme.SKY, **eta)
        self.eta_vr_span = Span(location=0.0, line_color=theme.BLUE, **eta)
        self.eta_max_label = Label(x=12.0, y=0.0, text="η^max", text_font_size="11px",
                                   text_color=theme.SKY, y_offset=-14)
        self.eta_vr_label = Label(x=12.0, y=0.0, text="(1−α)η^max", text_font_size="11px",
                                  text_color=theme.BLUE, y_offset=-14)
        #: The plots built so far (key → :class:`PlotView`; all of them unless ``defer``).
        self.views = {}
        self._panes = {}
        for spec in series.PLOTS[:FIRST_PAINT_PLOTS]:
            self._add_view(spec)
        # The first plot (transmissibility, the verdict's) is in the first paint; the others'
        # cells hold their place from it and get their figures after it (:meth:`show_extra`).
        self._later = {spec.key: pn.Column(min_height=PLOT_HEIGHT, min_width=270, margin=0,
                                           sizing_mode="stretch_width")
                       for spec in series.PLOTS[FIRST_PAINT_PLOTS:]}
        self._cells = [*self._panes.values(), *self._later.values()]
        if not defer:
            self.build_views()
        # The cell beside the first plot (the design map) holds its place from the first
        # paint and gets the map after it (:meth:`show_extra`): the map's cells are computed
        # after the first paint anyway, and its ~45 models follow them. It and the extra
        # cells may be given after the plots (:meth:`add`: built after the first paint).
        self._beside = None
        self._beside_cell = pn.Column(min_height=BESIDE_MIN_HEIGHT, margin=0,
                                      sizing_mode="stretch_width")
        self._cells.insert(1, self._beside_cell)
        self._extra = []
        # Two cells a row, each row wrapping to one a line where two do not fit (a phone): the
        # plots never move between layouts. Moving a pane re-parents its figure, and Panel's
        # clean-up of the old parent clears the figure's Python event callbacks (the map's
        # click did nothing on a phone; docs/upstream/panel-moved-pane-callbacks.md).
        self._cells = [self._styled(cell) for cell in self._cells]
        # A FlexBox, not a Row: Panel gives a stretching Row the sum of its cells' least
        # widths as its own, so it would never wrap.
        rows = [pn.FlexBox(*self._cells[i:i + 2], flex_wrap="wrap", sizing_mode="stretch_width")
                for i in range(0, len(self._cells), 2)]
        # The extra cells (below the fold) reach the browser after the first paint
        # (:meth:`show_extra`); their row is there from the start, empty.
        self._extra_row = pn.FlexBox(flex_wrap="wrap", sizing_mode="stretch_width")
        rows.append(self._extra_row)
        self._layout = pn.Column(self.legend, self.captions, *rows, sizing_mode="stretch_width",
                                 min_width=560, styles={"flex": "1 1 560px"})
        if beside is not None or extra is not None:
            self.add(beside, extra)
        self.columns = 2

    def _add_view(self, spec) -> None:
        view = self.views[spec.key] = PlotView(spec, self.x_range, self.units)
        if spec.key == "loss":
            for item in (self.eta_max_span, self.eta_vr_span, self.eta_max_label,
                         self.eta_vr_label):
                view.figure.add_layout(item)
        self._panes[spec.key] = pn.pane.Bokeh(view.figure, sizing_mode="stretch_width",
                                              min_width=270, margin=(0, 4))

    def build_views(self, most: int | None = None) -> bool:
        """Build the plots not built yet (once; ``most`` of them a call, all by default),
        showing what the others show once the last is built: the last update's lines and
        overlays, the tolerance bands and the measured points. True once all are built."""
        missing = [spec for spec in series.PLOTS if spec.key not in self.views]
        if not missing:
            return True
        for spec in missing[:most]:
            self._add_view(spec)
        if most is not None and len(missing) > most:
            return False
        if self._last is not None:
            self._shown_overlays = None  # the new plots' overlays too
            self.update(*self._last)
        if self.bands_of is not None:
            self.set_bands(self.bands_of)
        if self._points is not None:
            self.set_measured(self._points)
        return True

    @staticmethod
    def _layout_of(cell):
        """``cell``, or a component's layout."""
        while isinstance(cell, pn.viewable.Viewer):
            cell = cell.__panel__()
        return cell

    @classmethod
    def _styled(cls, cell):
        """``cell`` as a flex item of its row (a component: its layout)."""
        cell = cls._layout_of(cell)
        cell.styles = {**cell.styles, "flex": "1 1 270px"}
        return cell

    def add(self, beside=None, extra=None) -> None:
        """Give the cell beside the first plot (``beside``: the design map) and the extra
        cells (``extra``: below the fold); they reach the page with :meth:`show_extra`."""
        if beside is not None:
            self._beside = beside
        extra = [cell for cell in (extra if isinstance(extra, (list, tuple)) else [extra])
                 if cell is not None]
        self._extra.extend(self._styled(cell) for cell in extra)

    def show_extra(self) -> None:
        """Put the plots after the first, the cell beside the first plot and the extra cells
        (below the fold) in the page; once."""
        for part in self.extra_parts():
            part()

    def extra_parts(self) -> list:
        """:meth:`show_extra` in parts, each a function to call (a live page's server calls
        them a few at a time): two of the later plots a part, then the cell beside the first
        plot (the design map), then the extra cells; none once shown."""
        self.build_views()
        later = [(key, cell) for key, cell in self._later.items() if not cell.objects]
        parts = [lambda pair=later[i:i + 2]: self._fill(pair) for i in range(0, len(later), 2)]
        if self._beside is not None and not self._beside_cell.objects:
            parts.append(lambda: setattr(self._beside_cell, "objects",
                                         [self._layout_of(self._beside)]))
        if not self._extra_row.objects and self._extra:
            parts.append(lambda: setattr(self._extra_row, "objects", list(self._extra)))
        return parts

    def _fill(self, cells) -> None:
        for key, cell in cells:
            if not cell.objects:
                cell.objects = [self._panes[key]]

    def captions_html(self) -> str:
        """The plots' text alternatives, in the plots' units."""
        captions = "".join(f"<p>{html.escape(series.text_alternative(spec, self.units))}</p>"
                           for spec in series.PLOTS)
        return f"{captions}<p>{html.escape(series.NUMBERS_ARE)}</p>"

    def set_units(self, units: UnitSystem) -> None:
        """Show every plot in ``units`` (call under ``pn.io.hold``, then :meth:`update`): axis
        labels, hover readouts and text alternatives now, the bands and measured points
        restated; the lines with the next update."""
        if units is self.units:
            return
        self.units = units
        for view in self.views.values():
            view.set_units(units)
        self.captions.object = self.captions_html()
        if self.bands_of is not None:
            self.set_bands(self.bands_of)
        if self._points is not None:
            self.set_measured(self._points)

    def set_columns(self, n: int) -> None:
        """Two plots a row on a desktop, one on a phone (``n``): the rows wrap by themselves;
        this sets the least width the plots ask for."""
        if n == self.columns:
            return
        self._layout.param.update(min_width=280 * n, styles={"flex": f"1 1 {280 * n}px"})
        self.columns = n

    def set_bands(self, result) -> None:
        """Shade the tolerance bands (5-95 %) of a :class:`~vibring_core.tolerancing.Tolerance`
        on the plots that declare one (``PlotSpec.band``: (a) and (d)), or take them away
        (``None``)."""
        self.bands_of = result
        with frozen(self.views["ft"].figure):
            for key in series.BANDED:
                if key not in self.views:  # (built later, with the bands)
                    continue
                spec = series.PLOTS_BY_KEY[key]
                self.views[key].set_band(None if result is None else spec.shown(
                    spec.band(result), self.units))

    def set_measured(self, points: dict | None) -> None:
        """The load-frame records' points on plots (c) and (e) (:func:`app.ui.measured.
        measured_points`), or none; the legend says they are measured."""
        self._points = points
        for key in ("loss", "stiffness"):
            if key in self.views:  # (built later, with the points)
                self.views[key].set_points(None if points is None else points[key])
        self.measured_shown = bool(points and len(points["loss"]["f"]))
        self.legend.object = legend_html(dict(self._shown_overlays or ()),
                                         self.measured_shown)

    measured_shown = False

    @property
    def figures(self) -> dict:
        return {key: view.figure for key, view in self.views.items()}

    @property
    def sources(self) -> dict[str, ColumnDataSource]:
        return {key: view.source for key, view in self.views.items()}

    def update(self, spectra: Spectra, overlays: dict[str, tuple[str, Spectra]],
               reference: Spectra | None) -> None:
        """Assign every source in place (call under ``pn.io.hold``).

        ``overlays`` maps ``p0..p2`` to ``(label, spectra)`` on the same grid; ``reference`` is
        the pinned design's spectra, or ``None``.
        """
        self._last = (spectra, overlays, reference)
        slots = (*OVERLAYS, *NAMED)
        others = {name: overlays[name][1] if name in overlays else None for name in slots}
        others[REFERENCE] = reference
        shown = tuple((name, overlays[name][0]) for name in OVERLAYS if name in overlays)
        if reference is not None:
            shown += ((REFERENCE, "pinned"),)
        shown += tuple((name, overlays[name][0]) for name in NAMED if name in overlays)
        if shown != self._shown_overlays:
            # One walk of the model graph for the five plots' new renderers, not one each
            # (~100 ms each with the page's ~460 models: a pin took 0.53 s on the server).
            with frozen(self.views["ft"].figure):
                for view in self.views.values():
                    view.show_overlays([name for name, _ in shown])
            self.legend.object = legend_html(dict(shown), self.measured_shown)
            self._shown_overlays = shown
        for key, cols in series.columns(spectra, self.units).items():
            if key in self.views:  # (the others, once built: :meth:`build_views`)
                self.views[key].update(spectra, cols, others)
        target = spectra.derived.f_n_target_hz
        for view in self.views.values():
            view.target_span.location = target
        f = spectra.frequency_hz
        self.eta_max_span.location = self.eta_max_label.y = spectra.derived.eta_max
        self.eta_vr_span.location = self.eta_vr_label.y = spectra.derived.eta_vr_max
        self.eta_max_label.x = self.eta_vr_label.x = float(f[0]) * 1.15
        # With α = 0 the two levels coincide: the second label goes above its line.
        together = spectra.derived.eta_vr_max >= 0.97 * spectra.derived.eta_max
        offset = 4 if together else -14
        if self.eta_vr_label.y_offset != offset:
            self.eta_vr_label.y_offset = offset
        # η^max (eq 31) and (1−α)η^max (eq 50) bound a resistive shunt only: with a resonant
        # or negative-capacitance circuit they are not this design's, so they are not drawn.
        resistive = spectra.circuit is None or spectra.circuit.shunt == "resistive"
        for item in (self.eta_max_span, self.eta_vr_span, self.eta_max_label,
                     self.eta_vr_label):
            if item.visible != resistive:
                item.visible = resistive
        band = (float(f[0]), float(f[-1]))
        if (self.x_range.reset_start, self.x_range.reset_end) != band:
            # A new band: show it (a user's zoom within the old band is not kept).
            self.x_range.update(start=band[0], end=band[1], reset_start=band[0],
                                reset_end=band[1])

    def __panel__(self):
        return self._layout
