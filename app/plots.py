"""The five spectra plots (report Figs 37-40): one ColumnDataSource each, updated in place."""

from __future__ import annotations

import numpy as np
import panel as pn
import html

from bokeh.models import ColumnDataSource, HoverTool, Label, Range1d, Span
from bokeh.plotting import figure

from vibring_core.study import Spectra

from . import series, theme

OVERLAYS = ("p0", "p1", "p2")

#: key, title, y label, y axis type, hover format, secondary column (label, colour, dash)
PLOTS = (
    ("ft", "(a) Force transmissibility FT (eq 4)", "FT [dB]", "linear",
     "@y{0.00} dB", ("baseline", "no ring", theme.BLACK, "dotted")),
    ("compliance", "(b) Dynamic compliance |c| (step 7)", "|c| [µm/N]",
     "log", "@y{0.000e} µm/N", ("baseline", "no ring", theme.BLACK, "dotted")),
    ("loss", "(c) Loss factor (eqs 29, 50)", "loss factor η [-]", "linear", "@y{0.0000}",
     ("stack", "stack", theme.SKY, "dashed")),
    ("power", "(d) Mean power |P_L|/2 (eq 15)", "P_mean [mW]", "log",
     "@y{0.000e} mW", None),
    ("stiffness", "(e) Stiffness Re k (eqs 20, 42)", "Re k [N/µm]", "linear",
     "@y{0.0} N/µm", ("stack", "stack", theme.SKY, "dashed")),
)
PRIMARY_LABEL = {"ft": "ring", "compliance": "ring", "loss": "ring η_vr",
                 "power": "P_mean", "stiffness": "ring k_vr"}

#: Line styles: (colour, width, dash) of the design, the secondary lines and the
#: overlays, shared by the plots and the legend.
DESIGN_STYLE = (theme.BLUE, 2.4, "solid")
OVERLAY_STYLES = {name: (colour, 1.7, "solid") for name, colour in
                  zip(OVERLAYS, theme.PRESET_COLOURS)}
OVERLAY_STYLES["ref"] = (theme.REFERENCE_COLOUR, 2.0, "dashed")
SECONDARY_WIDTH = 1.6  # the baseline and stack lines
SVG_DASH = {"solid": "", "dashed": "6 4", "dotted": "2 3"}


def swatch(colour: str, width: float, dash: str) -> str:
    """A short line in SVG, drawn like the plotted line."""
    pattern = f' stroke-dasharray="{SVG_DASH[dash]}"' if SVG_DASH[dash] else ""
    return (f'<svg width="22" height="10" style="vertical-align:middle">'
            f'<line x1="1" y1="5" x2="21" y2="5" stroke="{colour}" stroke-width="{width}"'
            f'{pattern}/></svg>')


def legend_html(overlays: dict[str, str]) -> str:
    """One legend for all five plots: the design, the secondary lines of the plots that have
    them, and the overlays shown (``name → label``)."""
    entries = [(DESIGN_STYLE, "this design (ring)")]
    seconds: dict = {}
    for letter, (*_, secondary) in zip("abcde", PLOTS):
        if secondary:
            _, label, colour, dash = secondary
            seconds.setdefault((label, colour, dash), []).append(letter)
    for (label, colour, dash), plots in seconds.items():
        entries.append(((colour, SECONDARY_WIDTH, dash), f"{label} ({', '.join(plots)})"))
    entries += [(OVERLAY_STYLES[name], label) for name, label in overlays.items()]
    items = "".join(f'<span class="vr-key">{swatch(*style)} {html.escape(text)}</span>'
                    for style, text in entries)
    return f'<div class="vr-legend">{items}</div>'


class SpectraPlots(pn.viewable.Viewer):
    """Five linked log-frequency plots with hover, target-frequency marker and overlays."""

    def __init__(self, extra=None, **params):
        super().__init__(**params)
        self.sources: dict[str, ColumnDataSource] = {}
        self.figures: dict[str, figure] = {}
        self._target_spans: list[Span] = []
        self._overlay_renderers: dict[str, list] = {name: [] for name in (*OVERLAYS, "ref")}
        # Per figure: the always-drawn renderers, and the overlay ones.
        self._base: dict[str, list] = {}
        self._overlays_of: dict[str, dict] = {}
        # One HTML legend above the plots, not a Bokeh legend in each: BokehJS measures a legend's
        # DOM box on every paint, ~14 ms of browser time per slider step for five of them.
        self.legend = pn.pane.HTML(legend_html({}), sizing_mode="stretch_width",
                                   margin=(0, 10), stylesheets=[theme.CSS], name="legend")
        self._log_y: dict[str, bool] = {}
        self._lines: dict[str, list] = {}  # per plot: (renderer, column) of the lines on its source
        self._auto_y: dict[str, tuple] = {}  # the y range last set from the data, per plot
        self._shown_overlays: tuple | None = None
        self._overlay_drawn: dict = {}  # (plot, overlay) → the spectra last drawn there
        self.x_range = Range1d(10.0, 10_000.0)
        for spec in PLOTS:
            self._build(*spec)
        eta = dict(line_dash="dashed", line_width=1.2, dimension="width")
        self.eta_max_span = Span(location=0.0, line_color=theme.SKY, **eta)
        self.eta_vr_span = Span(location=0.0, line_color=theme.BLUE, **eta)
        self.eta_max_label = Label(x=12.0, y=0.0, text="η^max", text_font_size="11px",
                                   text_color=theme.SKY, y_offset=-14)
        self.eta_vr_label = Label(x=12.0, y=0.0, text="(1−α)η^max", text_font_size="11px",
                                  text_color=theme.BLUE, y_offset=-14)
        loss = self.figures["loss"]
        for item in (self.eta_max_span, self.eta_vr_span, self.eta_max_label,
                     self.eta_vr_label):
            loss.add_layout(item)
        cells = [pn.pane.Bokeh(self.figures[key], sizing_mode="stretch_width", min_width=270,
                               margin=(0, 4)) for key, *_ in PLOTS]
        if extra is not None:
            cells.append(extra)
        self._layout = pn.Column(
            self.legend,
            *[pn.Row(*cells[i:i + 2], sizing_mode="stretch_width") for i in range(0, 6, 2)],
            sizing_mode="stretch_width", min_width=560)

    def _build(self, key, title, ylabel, y_type, hover_fmt, secondary):
        empty = np.zeros(0)
        data = {"f": empty, "y": empty, "ref": empty, **{o: empty for o in OVERLAYS}}
        if secondary:
            data[secondary[0]] = empty
        source = ColumnDataSource(data=data, name=f"source_{key}")
        y_range = Range1d(1e-3, 1.0) if y_type == "log" else Range1d(0.0, 1.0)
        self._log_y[key] = y_type == "log"
        fig = figure(title=title, x_axis_type="log", y_axis_type=y_type, x_range=self.x_range,
                     y_range=y_range,
                     height=265, min_width=270, sizing_mode="stretch_width",
                     tools="pan,wheel_zoom,box_zoom,reset,save", toolbar_location="right",
                     name=f"plot_{key}", min_border_left=64, min_border_right=12,
                     min_border_top=8, min_border_bottom=40, output_backend="canvas")
        fig.xaxis.axis_label = "frequency f [Hz]"
        fig.yaxis.axis_label = ylabel
        for axis in (fig.xaxis, fig.yaxis):
            axis.axis_label_text_font_style = "normal"
            axis.axis_label_text_font_size = "12px"
            axis.major_label_text_font_size = "11px"
        fig.title.text_font_size = "13px"
        fig.title.text_font_style = "bold"
        overlays_here = {}
        self._lines[key] = []

        def line(column, style, visible=True):
            colour, width, dash = style
            r = fig.line("f", column, source=source, visible=visible, line_color=colour,
                         line_width=width, line_dash=dash)
            self._lines[key].append((r, column))
            return r

        main = line("y", DESIGN_STYLE)
        if secondary:
            col, _, colour, dash = secondary
            line(col, (colour, SECONDARY_WIDTH, dash))
        for name, style in OVERLAY_STYLES.items():
            r = line(name, style, visible=False)
            self._overlay_renderers[name].append(r)
            overlays_here[name] = r
        # Hidden overlays are detached from the figure: a renderer on the plot's source
        # re-processes every data change even when invisible.
        base_renderers = [r for r in fig.renderers if r not in overlays_here.values()]
        fig.renderers = base_renderers
        self._base[key] = base_renderers
        self._overlays_of[key] = overlays_here
        span = Span(location=800.0, dimension="height", line_dash="dashed",
                    line_color=theme.GREY, line_width=1.2)
        fig.add_layout(span)
        self._target_spans.append(span)
        fig.add_tools(HoverTool(renderers=[main], mode="vline",
                                tooltips=[("f", "@f{0.0} Hz"), (PRIMARY_LABEL[key], hover_fmt)]))
        fig.toolbar.logo = None
        self.sources[key] = source
        self.figures[key] = fig

    def update(self, spectra: Spectra, overlays: dict[str, tuple[str, Spectra]],
               reference: Spectra | None) -> None:
        """Assign every source in place (call under ``pn.io.hold``).

        ``overlays`` maps ``p0..p2`` to ``(label, spectra)`` on the same grid; ``reference`` is
        the pinned design's spectra, or ``None``.
        """
        f = spectra.frequency_hz
        cols = series.columns(spectra)
        zeros = np.zeros(f.size, dtype=np.float32)
        sources = {name: overlays[name][1] if name in overlays else None for name in OVERLAYS}
        sources["ref"] = reference
        for key, *_ in PLOTS:
            data = {"f": f, **cols[key]}
            primary = series.PRIMARY[key]
            # Overlay and reference columns are derived again only when their spectra change
            # (preset, pin, grid), not on every move of the design's own sliders.
            new_grid = len(self.sources[key].data["f"]) != f.size
            for name, other in sources.items():
                if not new_grid and self._overlay_drawn.get((key, name), ...) is other:
                    continue
                data[name] = zeros if other is None else primary(other)
                self._overlay_drawn[(key, name)] = other
            self._assign(self.sources[key], data)
        shown = tuple((name, overlays[name][0]) for name in OVERLAYS if name in overlays)
        if reference is not None:
            shown += (("ref", "pinned"),)
        if shown != self._shown_overlays:
            self._show_overlays(dict(shown))
            self._shown_overlays = shown
        for key in self.figures:
            self._fit_y(key)
        target = spectra.derived.f_n_target_hz
        for span in self._target_spans:
            span.location = target
        self.eta_max_span.location = self.eta_max_label.y = spectra.derived.eta_max
        self.eta_vr_span.location = self.eta_vr_label.y = spectra.derived.eta_vr_max
        self.eta_max_label.x = self.eta_vr_label.x = float(f[0]) * 1.15
        band = (float(f[0]), float(f[-1]))
        if (self.x_range.start, self.x_range.end) != band:
            self.x_range.update(start=band[0], end=band[1], reset_start=band[0],
                                reset_end=band[1])

    #: A y range is kept while the fitted one lies inside it and spans at least this fraction
    #: of it (in decades on a log axis): small slider steps then leave the axes still (no
    #: jittering ticks, nothing sent), and a range is refitted once the lines outgrow it or
    #: shrink well inside it.
    KEEP_FRACTION = 0.85

    def _fit_y(self, key: str) -> None:
        """Fit the y range to the lines shown, unless the user has zoomed or panned it (then
        only the reset tool's target moves, and a reset brings the fitting back)."""
        data = self.sources[key].data
        shown = [data[column] for r, column in self._lines[key] if r.visible]
        fitted = series.axis_range(shown, self._log_y[key])
        if fitted is None:
            return
        y = self.figures[key].y_range
        current = (y.start, y.end)
        # Fitting is on unless the user moved the range: it is still the one last fitted, or
        # the reset tool has just put it back on the reset target.
        auto = current in (self._auto_y.get(key, current), (y.reset_start, y.reset_end))
        target = current if auto else (y.reset_start, y.reset_end)
        if self._keeps(fitted, target, self._log_y[key]):
            return
        if auto:
            y.update(start=fitted[0], end=fitted[1], reset_start=fitted[0], reset_end=fitted[1])
            self._auto_y[key] = fitted
        else:
            y.update(reset_start=fitted[0], reset_end=fitted[1])

    @classmethod
    def _keeps(cls, fitted, shown, log: bool) -> bool:
        """Whether the range ``shown`` still serves data fitted by ``fitted``."""
        if None in shown or not shown[0] < shown[1]:
            return False
        lo, hi, s_lo, s_hi = (*fitted, *shown)
        if log:
            if min(lo, s_lo) <= 0.0:
                return False
            lo, hi, s_lo, s_hi = (np.log10(v) for v in (lo, hi, s_lo, s_hi))
        return s_lo <= lo and hi <= s_hi and (hi - lo) >= cls.KEEP_FRACTION * (s_hi - s_lo)

    def _show_overlays(self, labels: dict[str, str]) -> None:
        """Attach the shown overlays (and list them in the legend) and detach the others."""
        for name in (*OVERLAYS, "ref"):
            for r in self._overlay_renderers[name]:
                r.visible = name in labels
        for key, fig in self.figures.items():
            fig.renderers = self._base[key] + [self._overlays_of[key][name] for name in labels]
        self.legend.object = legend_html(labels)

    @staticmethod
    def _assign(source: ColumnDataSource, data: dict) -> None:
        """Send only the columns that changed, as float32 (display precision, half the bytes).

        A slider move usually changes the design's own columns; the grid, the overlays and the
        pinned reference stay, and are not sent again.
        """
        data = {k: np.asarray(v, dtype=np.float32) for k, v in data.items()}
        old = source.data
        if len(old["f"]) != len(data["f"]):  # a new grid: every column is new
            source.data = data
            return
        changed = {k: v for k, v in data.items() if not np.array_equal(old[k], v)}
        if changed:
            source.data.update(changed)

    def __panel__(self):
        return self._layout
