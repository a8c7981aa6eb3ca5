"""The five spectra plots (report Figs 37-40), drawn from :data:`app.ui.series.PLOTS` (each a
:class:`~app.ui.plot_view.PlotView`): their grid in the page, the legend and captions they
share, and one batched update of all five."""

from __future__ import annotations

import html

import panel as pn
from bokeh.models import ColumnDataSource, Label, Range1d, Span

from vibring_core.study import Spectra
from vibring_core.units import ENGINEERING, UnitSystem

from app.ui import series, theme
from app.ui.figures import frozen
from app.ui.plot_view import (FIRST_PAINT_PLOTS, NAMED, OVERLAYS, PLOT_HEIGHT, REFERENCE,
                              PlotView, legend_html)
from app.ui.widgets import HTML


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
