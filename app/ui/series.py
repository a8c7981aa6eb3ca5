"""What the five plots show, declared once: a :class:`PlotSpec` per plot (report Figs 37-40).

The core is SI, and so are the lines declared here; a plot shows them in the page's
:class:`~vibring_core.units.UnitSystem` (µm/N, mW, N/µm in engineering units; m/N, W, N/m in
SI). The plots, their data columns, hover readouts, the shared legend and the plotted-data CSV
all derive from :data:`PLOTS`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from vibring_core.checks import Check
from vibring_core.study import Spectra
from vibring_core.units import ENGINEERING, UnitSystem, decibels

from app.ui import theme

#: Line styles: (colour, width, dash).
DESIGN_STYLE = (theme.BLUE, 2.4, "solid")
SECONDARY_WIDTH = 1.6


def _gap_if_unbounded(values: np.ndarray) -> np.ndarray:
    """The undamped baseline is unbounded exactly at f_n,b: leave a gap there (NaN breaks the
    line in Bokeh and is ignored by auto-ranging) instead of an infinite sample."""
    return values if np.all(np.isfinite(values)) else np.where(np.isfinite(values), values,
                                                               np.nan)


def ft_db(s: Spectra) -> np.ndarray:
    """Force transmissibility [dB]."""
    return s.force_transmissibility_db


def baseline_ft_db(s: Spectra) -> np.ndarray:
    """Baseline (no ring) force transmissibility [dB], a gap where unbounded."""
    with np.errstate(over="ignore", divide="ignore"):
        return _gap_if_unbounded(decibels(np.abs(s.baseline_force_transmissibility)))


def compliance(s: Spectra) -> np.ndarray:
    """|c| [m/N]."""
    return np.abs(s.dynamic_compliance)


def baseline_compliance(s: Spectra) -> np.ndarray:
    """Baseline |c| [m/N], a gap where unbounded."""
    return _gap_if_unbounded(np.abs(s.baseline_dynamic_compliance))


#: The largest ring loss factor plotted where the ring's real stiffness reaches zero [-]: a
#: project choice, ten times any damping material's; the samples beside the zero (where
#: ``Im/Re k~_vr`` grows without bound) are a gap, so the line shows no peak that is not one.
LOSS_FACTOR_SHOWN_MAX = 10.0


def _bounded_loss(loss: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """A loss factor ``Im/Re k`` with a gap where ``Re k ≤ 0`` or ``|η|`` exceeds
    :data:`LOSS_FACTOR_SHOWN_MAX` (there it is unbounded: no spike is drawn); the array
    itself when nothing is."""
    unbounded = (stiffness.real <= 0.0) | (np.abs(loss) > LOSS_FACTOR_SHOWN_MAX)
    return np.where(unbounded, np.nan, loss) if unbounded.any() else loss


def ring_loss_factor(s: Spectra) -> np.ndarray:
    """η_vr [-]; where ``Re k~_vr`` reaches zero in the band (``ring_stiffness_zero_hz``) the
    loss factor is unbounded: a gap (:func:`_bounded_loss`), never a tall spike."""
    return _bounded_loss(s.ring_loss_factor, s.ring_stiffness)


def ring_loss_text(m) -> str:
    """The summary's peak ring loss factor in words: ``0.1155 at 823 Hz``, or unbounded where
    the ring's real stiffness reaches zero."""
    if m.peak_ring_loss_factor is None:
        return (f"unbounded (Re k_vr crosses zero at {m.ring_stiffness_zero_hz:.0f} Hz)")
    return f"{m.peak_ring_loss_factor:.4f} at {m.peak_ring_loss_factor_frequency_hz:.0f} Hz"


def stack_loss_factor(s: Spectra) -> np.ndarray:
    """η [-]: the stack's own ``Im/Re H`` (eq 20), a gap where unbounded (a resonant shunt
    drives ``Re H`` through zero too: :func:`_bounded_loss`)."""
    return _bounded_loss(s.stack_loss_factor, s.stack_stiffness)


def power_mean(s: Spectra) -> np.ndarray:
    """Mean electrical power [W]."""
    return s.power_mean


def ring_stiffness(s: Spectra) -> np.ndarray:
    """Re k~_vr [N/m]."""
    return s.ring_stiffness.real


def stack_stiffness(s: Spectra) -> np.ndarray:
    """Re k~ [N/m]."""
    return s.stack_stiffness.real


def ft_band_db(t) -> tuple[np.ndarray, np.ndarray]:
    """5 % and 95 % of FT [dB] at each frequency over a tolerance run's builds
    (:class:`~vibring_core.tolerancing.Tolerance`)."""
    return t.ft_db_bands[0], t.ft_db_bands[-1]


def power_band(t) -> tuple[np.ndarray, np.ndarray]:
    """5 % and 95 % of the mean power [W] at each frequency over a tolerance run's builds."""
    return t.power_mean_bands[0], t.power_mean_bands[-1]


#: SVG ``stroke-dasharray`` of each Bokeh line dash, for legends and the report's plots.
SVG_DASH = {"solid": "", "dashed": "6 4", "dotted": "2 3", "dashdot": "6 3 2 3"}


def dash_attribute(dash: str) -> str:
    """`` stroke-dasharray="…"`` for an SVG line drawn like Bokeh's ``dash`` (empty if solid)."""
    return f' stroke-dasharray="{SVG_DASH[dash]}"' if SVG_DASH[dash] else ""


def swatch(colour: str, width: float, dash: str) -> str:
    """A short line in SVG, drawn like the plotted line."""
    return (f'<svg width="22" height="10" style="vertical-align:middle" aria-hidden="true">'
            f'<line x1="1" y1="5" x2="21" y2="5" stroke="{colour}" stroke-width="{width}"'
            f'{dash_attribute(dash)}/></svg>')


@dataclass(frozen=True)
class Line:
    """One plotted quantity: its data column, legend/hover label, values and line style."""

    column: str
    label: str
    values: Callable[[Spectra], np.ndarray]
    style: tuple[str, float, str] = DESIGN_STYLE


@dataclass(frozen=True)
class PlotSpec:
    """One plot: title, y quantity and its SI unit, y axis, hover number format, the design's
    line and an optional second line of the same design (their values SI). Overlays (presets,
    the pinned design) draw ``primary`` of their own spectra. ``band``: the plot's tolerance
    band (5 %, 95 %) of a tolerance run [SI], where the plot shades one (``None``: none)."""

    key: str
    title: str
    quantity: str
    si_unit: str
    y_axis: str
    number_format: str
    primary: Line
    secondary: Line | None = None
    band: Callable | None = None
    #: The hover's number format where the values are shown in SI units, if not
    #: ``number_format`` (N/m: 1.234e+8, not 123400000.0).
    si_number_format: str | None = None

    @property
    def lines(self) -> tuple[Line, ...]:
        return (self.primary,) if self.secondary is None else (self.primary, self.secondary)

    def unit(self, units: UnitSystem = ENGINEERING) -> str:
        """The y unit shown in ``units`` (``µm/N``; ``-`` for a ratio)."""
        return units.unit(self.si_unit)

    def y_label(self, units: UnitSystem = ENGINEERING) -> str:
        """The y axis label in ``units``: ``|c| [µm/N]``."""
        return f"{self.quantity} [{self.unit(units)}]"

    def hover_format(self, units: UnitSystem = ENGINEERING) -> str:
        """The hover readout of the design's line: ``@y{0.000e} µm/N``."""
        unit = self.unit(units)
        return f"@y{{{self.number(units)}}}" + ("" if unit == "-" else f" {unit}")

    def number(self, units: UnitSystem = ENGINEERING) -> str:
        """The hover's number format in ``units`` (a Bokeh/numbro format)."""
        if self.si_number_format is not None and units.size(self.si_unit) == 1.0:
            return self.si_number_format
        return self.number_format

    def shown(self, values, units: UnitSystem = ENGINEERING):
        """SI values (array, or a tuple of arrays) in the unit shown in ``units``."""
        size = units.size(self.si_unit)
        if size == 1.0:
            return values
        if isinstance(values, tuple):
            return tuple(v / size for v in values)
        return values / size


_NO_RING = (theme.BLACK, SECONDARY_WIDTH, "dotted")
_STACK = (theme.SKY, SECONDARY_WIDTH, "dashed")

PLOTS: tuple[PlotSpec, ...] = (
    PlotSpec("ft", "(a) Force transmissibility FT (eq 4)", "FT", "dB", "linear",
             "0.00", Line("y", "ring", ft_db),
             Line("baseline", "no ring", baseline_ft_db, _NO_RING), band=ft_band_db),
    PlotSpec("compliance", "(b) Dynamic compliance |c| (step 7)", "|c|", "m/N", "log",
             "0.000e", Line("y", "ring", compliance),
             Line("baseline", "no ring", baseline_compliance, _NO_RING)),
    PlotSpec("loss", "(c) Loss factor (eqs 29, 50)", "loss factor η", "-", "linear",
             "0.0000", Line("y", "ring η_vr", ring_loss_factor),
             Line("stack", "stack", stack_loss_factor, _STACK)),
    PlotSpec("power", "(d) Mean power |P_L|/2 (eq 15)", "P_mean", "W", "log",
             "0.000e", Line("y", "P_mean", power_mean), band=power_band),
    PlotSpec("stiffness", "(e) Stiffness Re k (eqs 20, 42)", "Re k", "N/m", "linear",
             "0.0", Line("y", "ring k_vr", ring_stiffness),
             Line("stack", "stack", stack_stiffness, _STACK), si_number_format="0.000e"),
)
PLOTS_BY_KEY = {spec.key: spec for spec in PLOTS}
#: The plots that shade a tolerance band.
BANDED = tuple(spec.key for spec in PLOTS if spec.band is not None)


def legend_entries() -> list[tuple[tuple[str, float, str], str]]:
    """``(style, text)`` of the lines every plotted design has: the design, and each
    secondary line once, with the letters of the plots that draw it (``no ring (a, b)``)."""
    entries = [(DESIGN_STYLE, "this design (ring)")]
    seconds: dict = {}
    for letter, spec in zip("abcde", PLOTS):
        if spec.secondary:
            seconds.setdefault((spec.secondary.label, spec.secondary.style), []).append(letter)
    for (label, style), letters in seconds.items():
        entries.append((style, f"{label} ({', '.join(letters)})"))
    return entries


def columns(s: Spectra, units: UnitSystem = ENGINEERING) -> dict[str, dict[str, np.ndarray]]:
    """The current design's columns of every plot in ``units`` (the overlays are added by the
    plots)."""
    return {spec.key: {line.column: spec.shown(line.values(s), units) for line in spec.lines}
            for spec in PLOTS}


def plotted_table(s: Spectra, units: UnitSystem = ENGINEERING) -> list[tuple[str, np.ndarray]]:
    """``(header, values)`` of every plotted line in ``units``, as the plots show them,
    headed ``plot key, line label [unit]`` and led by the frequency."""
    out = [("frequency [Hz]", s.frequency_hz)]
    for spec in PLOTS:
        for line in spec.lines:
            label = "design" if line is spec.primary else line.label
            out.append((f"{spec.key} {label} [{spec.unit(units)}]",
                        spec.shown(line.values(s), units)))
    return out


def plotted_csv(s: Spectra, overlays: dict | None = None, bands: dict | None = None,
                units: UnitSystem = ENGINEERING) -> str:
    """The plotted lines as CSV in ``units`` (:func:`plotted_table`), headed by ``#`` lines
    that name the units and give the design's inputs (SI, plain values, as in a link; an
    input its circuit does not use is left out), so that the file says which design it shows.
    ``overlays`` (label → spectra on the same grid: presets, the pinned reference, named
    designs) add each plot's primary line under their label, ``bands`` (plot key → (5 %,
    95 %) [SI]) the tolerance band: as the plots show them. A gap in a plotted line (the
    unbounded baseline sample) is an empty field."""
    lines = [f"# vibring plotted data, {units.name} units (each column's unit in its "
             "header); design inputs (SI):"]
    lines += [f"# {name} = {value}" for name, value in s.inputs.items() if value is not None]
    table = plotted_table(s, units)
    for label, other in (overlays or {}).items():
        if other.frequency_hz.shape != s.frequency_hz.shape:
            continue  # not on this grid (it is not plotted either)
        clean = " ".join(str(label).replace(",", " ").split())
        for spec in PLOTS:
            table.append((f"{spec.key} {clean} [{spec.unit(units)}]",
                          spec.shown(spec.primary.values(other), units)))
    for key, (low, high) in (bands or {}).items():
        spec = PLOTS_BY_KEY[key]
        unit = spec.unit(units)
        low, high = spec.shown((np.asarray(low, dtype=float), np.asarray(high, dtype=float)),
                               units)
        table.append((f"{key} band 5 % [{unit}]", low))
        table.append((f"{key} band 95 % [{unit}]", high))
    lines.append(",".join(h for h, _ in table))
    for row in zip(*(values for _, values in table)):
        lines.append(",".join(f"{v:.9g}" if np.isfinite(v) else "" for v in row))
    return "\n".join(lines) + "\n"


#: Each y axis shows the data with this fraction of its span added at either end (in log10 for
#: a log axis), as Bokeh's auto-ranging does by default.
RANGE_PADDING = 0.05


def axis_range(columns, log: bool = False) -> tuple[float, float] | None:
    """``(start, end)`` of a y axis showing every finite sample of ``columns`` (and only the
    positive ones on a log axis), padded by :data:`RANGE_PADDING`; ``None`` if none is shown.

    The explorer sets its y ranges from here, with the data, rather than letting BokehJS
    auto-range: an auto range changes during the paint that follows a data update, which
    makes BokehJS paint every plot a second time.
    """
    lo, hi = np.inf, -np.inf
    for column in columns:
        c = np.asarray(column)
        if c.size == 0:
            continue
        c_lo, c_hi = c.min(), c.max()  # NaN or inf only where a gap was left (rare)
        if log or not (np.isfinite(c_lo) and np.isfinite(c_hi)):
            keep = np.isfinite(c) & (c > 0.0) if log else np.isfinite(c)
            if not keep.any():
                continue
            c_lo, c_hi = c[keep].min(), c[keep].max()
        lo, hi = min(lo, float(c_lo)), max(hi, float(c_hi))
    if lo > hi:
        return None
    if log:
        lo, hi = np.log10(lo), np.log10(hi)
    span = hi - lo
    if span <= 0.0:  # a flat line: give it some room
        span = abs(hi) if hi != 0.0 else 1.0
    lo, hi = lo - RANGE_PADDING * span, hi + RANGE_PADDING * span
    return (float(10.0**lo), float(10.0**hi)) if log else (float(lo), float(hi))


def text_alternative(spec: PlotSpec, units: UnitSystem = ENGINEERING) -> str:
    """What a plot shows, in words, for screen readers (the canvas has no text)."""
    lines = " and ".join(line.label for line in spec.lines)
    return (f"Plot {spec.title}: {spec.y_label(units)} ({spec.y_axis} scale) against frequency "
            f"f [Hz] (log scale); this design's lines: {lines}.")


#: Said after the five text alternatives: where the numbers are.
NUMBERS_ARE = ("The headline above gives this design's numbers; the sidebar's "
               "'Plotted data CSV' download holds every plotted value.")


def circuit_text(spectra: Spectra, units: UnitSystem = ENGINEERING) -> str | None:
    """The shunt circuit in words, for any circuit but the report's (``None`` for a resistor at
    R_L^max): ``resonant (optimal): R = 79.64 Ω, L = 27.97 mH, K = 0.457``."""
    c = spectra.circuit
    if c is None:
        return None
    parts = [f"R = {c.resistance:.4g} Ω"]
    if c.inductance is not None:
        parts.append(f"L = {units.text(c.inductance, 'H')}")
    if c.negative_capacitance is not None:
        ratio = c.negative_capacitance / spectra.inputs["capacitance"]
        parts.append(f"C_n = {units.text(c.negative_capacitance, 'F')} (c = {ratio:.3f})")
    if c.modal_coupling is not None:
        parts.append(f"K = {c.modal_coupling:.3f}")
    return f"{c.shunt.replace('_', ' ')} ({c.tuning}): " + ", ".join(parts)


#: Short names of the circuits, for narrow tables.
CIRCUIT_SYMBOLS = {"resistive": "R", "resonant": "R-L", "negative_capacitance": "R, −C_n"}


def parts_rows(spectra: Spectra,
               units: UnitSystem = ENGINEERING) -> list[tuple[str, str, str]]:
    """The parts of the ring as built, for the report and "Design numbers": ``(symbol, what,
    value)`` in ``units``: the shunt circuit and its tuning with the values in use (R, L,
    C_n; the report's resistor R_L^max), the links' k_bl and the stack as the ring sees it
    (κ_eff, k_sc), the cage."""
    d, c, p = spectra.derived, spectra.circuit, spectra.inputs
    rows = []
    if c is None:
        rows.append(("shunt", "resistive · rule (R_L^max of eq 30)", "R · rule"))
        if d.r_l_ohm is not None:
            rows.append(("R", "shunt resistance in use", f"{d.r_l_ohm:.4g} Ω"))
        else:
            rows.append(("R·C", "the resistor as its time constant (no C given)",
                         units.text(d.rc_s, "s")))
    else:
        rows.append(("shunt", f"{c.shunt.replace('_', ' ')} · {c.tuning}",
                     f"{CIRCUIT_SYMBOLS[c.shunt]} · {c.tuning}"))
        rows.append(("R", "shunt resistance in use", f"{c.resistance:.4g} Ω"))
        if c.inductance is not None:
            rows.append(("L", "shunt inductance in use", units.text(c.inductance, "H")))
        if c.negative_capacitance is not None:
            rows.append(("C_n", "negative capacitance in use (active; "
                         f"c = C_n/C = {c.negative_capacitance / p['capacitance']:.3f})",
                         units.text(c.negative_capacitance, "F")))
    if p.get("capacitance") is not None:
        rows.append(("C", "stack capacitance", units.text(p["capacitance"], "F")))
    if p.get("link_stiffness") is not None:
        rows.append(("k_bl", "link blocking stiffness", units.text(p["link_stiffness"], "N/m")))
        rows.append(("κ_eff", f"stack coupling through the links (stack {d.stack_kappa:.4f})",
                     f"{d.kappa_eff:.4f}"))
    rows.append(("k_sc", "stack short-circuit stiffness as the ring sees it",
                 units.text(d.k_sc_n_per_m, "N/m")))
    rows.append(("k_cage", "cage stiffness", units.text(d.k_cage_n_per_m, "N/m")))
    built = spectra.built_ring_stiffness_at_fn
    if built is not None:
        rows.append(("Re k̃_vr", "the ring as built at f_n", units.text(built.real, "N/m")))
    return rows


#: The "-" checks whose value is a share: their margins are fractions (percent points in
#: engineering units); the other "-" ones (ratios, κ) are numbers.
SHARE_CHECKS = ("frequency_shift", "link_angle_linearization", "loss_factor_tuning",
                "realisable_stack")


def margin_text(c: Check, units: UnitSystem = ENGINEERING) -> str:
    """``"margin +9.31 dB"``, ``"past its limit by 12.4 N"``, ``"margin unbounded"`` or ``""``
    (no limit to measure against), in ``units``."""
    if c.unbounded:
        return "margin unbounded"
    if c.margin is None:
        return ""
    if c.unit == "-":
        number = (units.fraction(abs(c.margin)) if c.id in SHARE_CHECKS
                  else f"{abs(c.margin):.3g}")
    else:
        number = units.text(abs(c.margin), c.unit, ".3g")
    return f"margin {number}" if c.margin >= 0 else f"past its limit by {number}"
