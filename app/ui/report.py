"""A printable one-page report of a design: inputs, headline, verdict and checks, and the five
plots (inline SVG) with their legend. The page's "Report (HTML)" download and ``vibring
report`` write the same file. Needs neither Panel nor a browser; every text is escaped.
"""

from __future__ import annotations

import html
import math

import numpy as np

from vibring_core import Design
from vibring_core.design import LIMITS, SHUNT, is_choice
from vibring_core.checks import DERATING_NOTE, VERDICT_STATUS, Check, verdict
from vibring_core.local_sensitivity import Sensitivity, spectra_sensitivity
from vibring_core.study import Spectra
from vibring_core.units import ENGINEERING, UnitSystem

from app.ui import series, theme

#: Size of one plot [px]; three plots a row fit A4 landscape.
PLOT_W, PLOT_H = 345, 148
MARGIN = dict(left=52, right=20, top=22, bottom=34)


def _fmt(v: float) -> str:
    """A tick label: plain for 0.001 … 99999, else with an exponent."""
    if v == 0 or 1e-3 <= abs(v) < 1e5:
        return f"{v:.6g}"
    return f"{v:.0e}".replace("e+0", "e").replace("e-0", "e-")


def _log_ticks(lo: float, hi: float) -> list[float]:
    return [10.0**k for k in range(math.ceil(math.log10(lo) - 1e-9),
                                   math.floor(math.log10(hi) + 1e-9) + 1)]


def _linear_ticks(lo: float, hi: float, n: int = 5) -> list[float]:
    span = hi - lo
    if not span > 0:
        return [lo]
    raw = span / n
    step = 10.0 ** math.floor(math.log10(raw))
    for m in (1, 2, 2.5, 5, 10):
        if raw <= m * step:
            step *= m
            break
    start = math.ceil(lo / step) * step
    return [start + i * step for i in range(int((hi - start) / step + 1e-9) + 1)]


def svg_plot(spec: series.PlotSpec, frequency: np.ndarray,
             lines: list[tuple[np.ndarray, tuple[str, float, str]]],
             marker_hz: float | None = None, units: UnitSystem = ENGINEERING) -> str:
    """One plot as SVG: log frequency axis, ``spec``'s y axis, each line with its style; a
    gap (NaN) in a line breaks it."""
    w, h = PLOT_W, PLOT_H
    x0, x1 = MARGIN["left"], w - MARGIN["right"]
    y0, y1 = h - MARGIN["bottom"], MARGIN["top"]
    log_y = spec.y_axis == "log"
    f_lo, f_hi = float(frequency[0]), float(frequency[-1])
    y_lo, y_hi = series.axis_range([v for v, _ in lines], log_y) or (0.0, 1.0)

    def px(f):
        return x0 + (math.log10(f) - math.log10(f_lo)) / (math.log10(f_hi)
                                                         - math.log10(f_lo)) * (x1 - x0)

    def py(v):
        if log_y:
            t = (math.log10(v) - math.log10(y_lo)) / (math.log10(y_hi) - math.log10(y_lo))
        else:
            t = (v - y_lo) / (y_hi - y_lo)
        return y0 + t * (y1 - y0)

    out = [f'<svg class="vr-plot" width="{w}" height="{h}" viewBox="0 0 {w} {h}" '
           f'role="img" aria-label="{html.escape(spec.title)}" '
           f'xmlns="http://www.w3.org/2000/svg" font-family="DejaVu Sans, sans-serif">',
           f'<text x="{x0}" y="14" font-size="11" font-weight="bold">'
           f'{html.escape(spec.title)}</text>',
           f'<rect x="{x0}" y="{y1}" width="{x1 - x0}" height="{y0 - y1}" fill="none" '
           f'stroke="#999" stroke-width="0.8"/>']
    for f in _log_ticks(f_lo, f_hi):
        x = px(f)
        out.append(f'<line x1="{x:.1f}" y1="{y1}" x2="{x:.1f}" y2="{y0}" stroke="#e5e5e5"/>'
                   f'<text x="{x:.1f}" y="{y0 + 12}" font-size="9" text-anchor="middle">'
                   f'{_fmt(f)}</text>')
    y_ticks = _log_ticks(y_lo, y_hi) if log_y else _linear_ticks(y_lo, y_hi)
    for v in y_ticks:
        y = py(v)
        out.append(f'<line x1="{x0}" y1="{y:.1f}" x2="{x1}" y2="{y:.1f}" stroke="#e5e5e5"/>'
                   f'<text x="{x0 - 4}" y="{y + 3:.1f}" font-size="9" text-anchor="end">'
                   f'{_fmt(v)}</text>')
    out.append(f'<text x="{(x0 + x1) / 2}" y="{h - 4}" font-size="10" text-anchor="middle">'
               'frequency f [Hz]</text>'
               f'<text x="11" y="{(y0 + y1) / 2}" font-size="10" text-anchor="middle" '
               f'transform="rotate(-90 11 {(y0 + y1) / 2})">'
               f'{html.escape(spec.y_label(units))}</text>')
    if marker_hz is not None and f_lo <= marker_hz <= f_hi:
        x = px(marker_hz)
        out.append(f'<line x1="{x:.1f}" y1="{y1}" x2="{x:.1f}" y2="{y0}" stroke="{theme.GREY}" '
                   'stroke-dasharray="4 3"/>')
    out.append(f'<clipPath id="c-{spec.key}"><rect x="{x0}" y="{y1}" width="{x1 - x0}" '
               f'height="{y0 - y1}"/></clipPath><g clip-path="url(#c-{spec.key})">')
    for values, (colour, width, dash) in lines:
        for segment in _segments(frequency, values, log_y):
            points = " ".join(f"{px(f):.1f},{py(v):.1f}" for f, v in segment)
            out.append(f'<polyline points="{points}" fill="none" stroke="{colour}" '
                       f'stroke-width="{width}"{series.dash_attribute(dash)}/>')
    out.append("</g></svg>")
    return "".join(out)


def _segments(frequency, values, log_y: bool, most: int = 400):
    """Runs of drawable samples (finite, and positive on a log axis), thinned to ``most``."""
    step = max(1, len(frequency) // most)
    f, v = frequency[::step], np.asarray(values, dtype=float)[::step]
    ok = np.isfinite(v) & ((v > 0) if log_y else True)
    run: list = []
    for fi, vi, good in zip(f, v, ok):
        if good:
            run.append((float(fi), float(vi)))
        elif run:
            yield run
            run = []
    if run:
        yield run


def _legend() -> str:
    return "".join(f'<span class="key">{series.swatch(*style)} {html.escape(text)}</span>'
                   for style, text in series.legend_entries())


CSS = """
@page { size: A4 landscape; margin: 8mm; }
body { font-family: DejaVu Sans, Verdana, sans-serif; font-size: 10px; color: #222;
       margin: 0; }
h1 { font-size: 15px; margin: 0 0 2px 0; color: #0072B2; }
.sub { color: #555; margin-bottom: 4px; }
.top { display: flex; gap: 10px; }
table { border-collapse: collapse; }
td, th { padding: 0 5px; border-bottom: 1px solid #e5e5e5; text-align: left;
         vertical-align: top; line-height: 1.25; }
.inputs td { font-size: 9px; white-space: nowrap; }
.headline b { font-size: 13px; color: #0072B2; }
.parts { font-size: 9px; margin: 2px 0 4px; }
.verdict { font-weight: bold; padding: 2px 6px; border-radius: 3px; display: inline-block; }
.plots { display: flex; flex-wrap: wrap; gap: 2px 8px; }
.key { margin-right: 14px; white-space: nowrap; }
.checks td { font-size: 9px; line-height: 1.15; }
.checks td:nth-child(2) { white-space: nowrap; }
.checks .margin { color: #444; }
.status { font-weight: bold; text-transform: uppercase; }
.note { font-size: 8px; color: #555; margin-top: 2px; }
.vr-headline { font-size: 9px !important; margin: 1px 0; }
.vr-headline span { margin-right: 10px; }
.named table { margin-bottom: 6px; }
"""


def _moved(value: float) -> str:
    return "no peak" if not math.isfinite(value) else f"{value:+.2f}".replace("-", "−")


def sensitivity_html(result: Sensitivity, units: UnitSystem = ENGINEERING) -> str:
    """The sensitivities in one line: each input ± its tolerance and the peak-FT changes
    [dB] at − and + tolerance, largest first; "no peak" where the move leaves the ring
    unstable or undamped (the page's tornado chart, in numbers)."""
    what = ("each part alone, the circuit's values fixed" if result.mode == "as built"
            else "each design input alone, the ring re-tuned")
    items = " · ".join(f"{html.escape(label)}: {_moved(lo)} / {_moved(hi)}"
                       for label, lo, hi in zip(result.labels(units), result.low, result.high))
    return (f'<div class="parts" id="sensitivity"><b>Sensitivity {html.escape(result.mode)}'
            f'</b> ({html.escape(what)}; Δ peak FT [dB] at − / + tol): {items}</div>')


def _margin(c: Check, units: UnitSystem = ENGINEERING) -> str:
    text = series.margin_text(c, units)
    return f' <span class="margin">[{html.escape(text)}]</span>' if text else ""


def stamp() -> str:
    """``vibring 0.1.0 · 2026-12-22 (UTC)``: which version made a report, and when."""
    import datetime
    from importlib.metadata import PackageNotFoundError, version

    try:
        ours = version("vibring")
    except PackageNotFoundError:  # a checkout run without installing it
        ours = "unknown version"
    return f"vibring {ours} · {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d} (UTC)"


def report_html(design: Design, spectra: Spectra, checks: list[Check],
                given_ring: bool = False, named: dict | None = None,
                yield_html: str | None = None,
                sensitivity: Sensitivity | None = None,
                units: UnitSystem = ENGINEERING) -> str:
    """The report as a standalone HTML document: its first page prints on one A4 landscape
    page; ``given_ring``: ``spectra`` are of a ring given by its parts (its "Parts as built"
    are the hardware; the inputs' κ, α, β what it implies), not of the ring ``design``
    derives. ``named`` (name → ``(Spectra, checks)``): the named designs on a second page,
    their results and their inputs and parts side by side with this design's; ``yield_html``:
    the page's tolerance line for this design, under the headline (both as the page shows
    them); ``sensitivity``: the one-at-a-time sensitivities to print (the page's, in its
    mode), by default those of the ring ``spectra`` evaluated, as built
    (:func:`~vibring_core.local_sensitivity.spectra_sensitivity`); ``units``: the unit system
    every number is written in, as the page shows it (the sub-title names it). Stamped with
    the version and the date."""
    m, d = spectra.summary, spectra.derived
    parameters = type(design).input_parameters()
    inputs = "".join(
        f"<tr><td>{html.escape(p.spec.symbol)}</td><td>{html.escape(p.label)}</td>"
        f"<td>{html.escape(_input_text(p, spectra.inputs[name], units))}</td></tr>"
        for name, p in parameters.items() if _shown(p, spectra.inputs[name]))
    parts = " · ".join(f'<span title="{html.escape(b)}">{html.escape(a)} = {html.escape(c)}'
                       f'</span>' for a, b, c in series.parts_rows(spectra, units))
    overall = verdict(checks)
    status = VERDICT_STATUS[overall]
    fg, bg = theme.STATUS_COLOURS[status]
    reduction = ("unbounded baseline (η_b = 0)" if m.ft_reduction_db is None else
                 f"{m.ft_reduction_db:.2f} dB (baseline {m.baseline_peak_ft_db:.2f} dB)")
    headline = (f'<b>Peak FT: {m.peak_ft_db:.2f} dB</b> · reduction {reduction} · f_n '
                f'{m.peak_ft_frequency_hz:.1f} Hz achieved vs {d.f_n_target_hz:.1f} Hz target'
                f' · peak ring η_vr {series.ring_loss_text(m)} · peak P_mean '
                f'{units.text(m.peak_power_mean_w, "W")} · peak ring force '
                f'{m.peak_radial_force_n:.1f} N')
    if m.peak_stack_voltage_v is not None:  # the circuit and its values: "Parts as built"
        headline += f" · peak stack voltage {m.peak_stack_voltage_v:.3g} V"
    rows = "".join(
        f'<tr><td class="status" style="color:{theme.STATUS_COLOURS[c.status][0]}">'
        f'{html.escape(c.status)}</td><td><b>{html.escape(c.title)}</b></td>'
        f'<td>{html.escape(c.message_in(units))}{_margin(c, units)}</td></tr>'
        for c in checks)
    note = (f'<div class="note">{html.escape(DERATING_NOTE)}</div>'
            if any("derated" in c.message for c in checks) else "")
    inputs_title = ("Inputs (a ring given by its parts: κ, α, β are what it implies)"
                    if given_ring else "Inputs")
    if sensitivity is None:
        sensitivity = spectra_sensitivity(spectra)
    columns = series.columns(spectra, units)
    plots = []
    for spec in series.PLOTS:
        lines = [(columns[spec.key][line.column], line.style)
                 for line in reversed(spec.lines)]  # the design on top
        plots.append(svg_plot(spec, spectra.frequency_hz, lines, d.f_n_target_hz, units))
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>vibring report: Peak FT {m.peak_ft_db:.2f} dB, {html.escape(overall)}</title>
<style>{CSS}</style></head><body>
<h1>Vibration-ring design report</h1>
<div class="sub">{html.escape(stamp())} · model: <i>The Vibration Ring</i>, NASA Seedling Fund
Phase 1 Final Report (eq, Table and Fig. numbers cite it) · {html.escape(units.name)}
units</div>
<div class="headline">{headline}</div>{yield_html or ""}
<div class="parts" id="parts"><b>Parts as built:</b> {parts}</div>
{sensitivity_html(sensitivity, units)}
<div class="top">
<table class="inputs"><tr><th colspan="3">{inputs_title}</th></tr>{inputs}</table>
<div><div class="verdict" id="verdict" style="color:{fg};background:{bg};border:1px solid {fg}">
Verdict: {html.escape(overall)}</div>
<table class="checks">{rows}</table>{note}</div>
</div>
<div class="legend">{_legend()}<span class="key">- - target β·f_n,b</span></div>
<div class="plots">{"".join(plots)}</div>
{_named_page(spectra, checks, named, units)}</body></html>
"""


def _named_page(spectra: Spectra, checks: list[Check], named: dict | None,
                units: UnitSystem = ENGINEERING) -> str:
    """The named designs' page: their results, then their inputs and parts, beside this
    design's (the explorer's own tables)."""
    if not named:
        return ""
    from app.ui.summary import named_tables_html

    return ('<div class="named" style="break-before: page">'
            + named_tables_html(spectra, checks, named, units) + "</div>\n")


def _shown(p, value) -> bool:
    """Whether the report lists an input: the report's own inputs always; the others (the
    shunt circuit, link compliance, step 3's method, the ratings the checks use) where they
    differ from the report's model, so the page stays one page. The checks quote the
    ratings they judge against."""
    if p.spec.group in (SHUNT, LIMITS) or is_choice(p) or p.allow_None:
        return value is not None and value != p.default or p.name == "capacitance"
    return True


def _input_text(p, value, units: UnitSystem = ENGINEERING) -> str:
    """An input as the report lists it, in ``units`` (6 significant digits)."""
    if value is None:
        return "none"
    if isinstance(value, str):  # a choice (shunt circuit, tuning)
        return value
    if isinstance(value, int):
        return repr(value)
    return units.text(value, p.spec.unit, ".6g")
