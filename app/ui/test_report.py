"""The printable page of a load-frame campaign (``vibring test-report``).

One standalone HTML page: the parts identified with their ± and what the tests could not
tell apart, the design consequence (the calibrated ring in the driveline next to the design
intent), measured against fitted stiffness and loss factor for every test, the hysteresis
loop of one dwell, and the quality of every dwell. Plots are inline SVG (no script), so the
page prints and archives as it is. Every text from a record (file names, notes) is escaped.
"""

from __future__ import annotations

import html
import math
import zlib

import numpy as np
from vibring_core.units import ENGINEERING, UnitSystem

from app.ui import theme

W, H = 460, 250
M = {"left": 64, "right": 12, "top": 22, "bottom": 34}
COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b",
           "#e377c2")
CSS = """
body{font-family:"DejaVu Sans",sans-serif;margin:18px;color:#222;font-size:12px}
h1{font-size:18px;margin:0 0 4px} h2{font-size:14px;margin:14px 0 4px}
.sub{color:#555;margin-bottom:8px} table{border-collapse:collapse;margin:4px 0}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:right} th{background:#f3f3f3}
td.l,th.l{text-align:left} .plots{display:flex;flex-wrap:wrap;gap:8px}
.note{color:#8a4b00} .bad{color:#b00020}
@media print{body{margin:8mm} .plots{page-break-inside:avoid}}
"""


def _fmt(v: float) -> str:
    if v == 0:
        return "0"
    a = abs(v)
    if 1e3 <= a < 1e6 and v == round(v):
        return f"{v:.0f}"
    if 1e-2 <= a < 1e5:
        return f"{v:.4g}"
    return f"{v:.3g}"


def _ticks(lo: float, hi: float, log: bool) -> list[float]:
    if log:
        return [10.0 ** e for e in range(math.floor(math.log10(lo)),
                                         math.ceil(math.log10(hi)) + 1)
                if lo <= 10.0 ** e <= hi] or [lo, hi]
    span = hi - lo or abs(hi) or 1.0
    step = 10.0 ** math.floor(math.log10(span / 5))
    for m in (1, 2, 2.5, 5, 10):
        if span / (m * step) <= 6:
            step *= m
            break
    start = math.ceil(lo / step) * step
    return [start + i * step for i in range(int((hi - start) / step + 1e-9) + 1)]


def svg_xy(title: str, x_label: str, y_label: str, series: list[dict], log_x: bool = True,
           log_y: bool = False, width: int = W, height: int = H) -> str:
    """A plot as SVG: each series ``{"x", "y", "colour", "kind": "line"|"points", "err"}``
    (``err``: ± of ``y`` drawn as bars)."""
    W, H = width, height  # noqa: N806 (the figure's own size)
    x0, x1 = M["left"], W - M["right"]
    y0, y1 = H - M["bottom"], M["top"]
    xs = np.concatenate([np.asarray(s["x"], float) for s in series])
    ys = np.concatenate([np.asarray(s["y"], float) for s in series])
    ok = np.isfinite(xs) & np.isfinite(ys) & ((xs > 0) if log_x else True) \
        & ((ys > 0) if log_y else True)
    if not ok.any():
        return f'<svg width="{W}" height="{H}"><text x="10" y="20">{html.escape(title)}: ' \
               'nothing finite to draw</text></svg>'
    x_lo, x_hi = float(xs[ok].min()), float(xs[ok].max())
    y_lo, y_hi = float(ys[ok].min()), float(ys[ok].max())
    if log_y:
        y_lo, y_hi = y_lo / 1.2, y_hi * 1.2
    else:
        pad = 0.08 * (y_hi - y_lo or abs(y_hi) or 1.0)
        y_lo, y_hi = y_lo - pad, y_hi + pad
    if x_hi == x_lo:
        x_lo, x_hi = (x_lo / 2, x_hi * 2) if log_x else (x_lo - 1, x_hi + 1)
    if any(s.get("kind") == "points" for s in series):  # room for the outer points
        if log_x:
            x_lo, x_hi = x_lo / 1.12, x_hi * 1.12
        else:
            pad = 0.04 * (x_hi - x_lo)
            x_lo, x_hi = x_lo - pad, x_hi + pad

    def tx(v):
        if log_x:
            return x0 + (math.log10(v) - math.log10(x_lo)) / (math.log10(x_hi)
                                                               - math.log10(x_lo)) * (x1 - x0)
        return x0 + (v - x_lo) / (x_hi - x_lo) * (x1 - x0)

    def ty(v):
        if log_y:
            t = (math.log10(v) - math.log10(y_lo)) / (math.log10(y_hi) - math.log10(y_lo))
        else:
            t = (v - y_lo) / (y_hi - y_lo)
        return y0 + t * (y1 - y0)

    out = [f'<svg width="{W}" height="{H}" viewBox="0 0 {W} {H}" role="img" '
           f'aria-label="{html.escape(title)}" xmlns="http://www.w3.org/2000/svg" '
           'font-family="DejaVu Sans, sans-serif">',
           f'<text x="{x0}" y="14" font-size="11" font-weight="bold">{html.escape(title)}'
           '</text>',
           f'<rect x="{x0}" y="{y1}" width="{x1 - x0}" height="{y0 - y1}" fill="none" '
           'stroke="#999" stroke-width="0.8"/>']
    for v in _ticks(x_lo, x_hi, log_x):
        x = tx(v)
        out.append(f'<line x1="{x:.1f}" y1="{y1}" x2="{x:.1f}" y2="{y0}" stroke="#eee"/>'
                   f'<text x="{x:.1f}" y="{y0 + 12}" font-size="9" text-anchor="middle">'
                   f'{_fmt(v)}</text>')
    for v in _ticks(y_lo, y_hi, log_y):
        y = ty(v)
        out.append(f'<line x1="{x0}" y1="{y:.1f}" x2="{x1}" y2="{y:.1f}" stroke="#eee"/>'
                   f'<text x="{x0 - 4}" y="{y + 3:.1f}" font-size="9" text-anchor="end">'
                   f'{_fmt(v)}</text>')
    out.append(f'<text x="{(x0 + x1) / 2}" y="{H - 4}" font-size="10" text-anchor="middle">'
               f'{html.escape(x_label)}</text><text x="11" y="{(y0 + y1) / 2}" font-size="10" '
               f'text-anchor="middle" transform="rotate(-90 11 {(y0 + y1) / 2})">'
               f'{html.escape(y_label)}</text>')
    out.append(f'<clipPath id="c{zlib.crc32(title.encode()) % 10**8}"><rect x="{x0}" y="{y1}" '
               f'width="{x1 - x0}" height="{y0 - y1}"/></clipPath>'
               f'<g clip-path="url(#c{zlib.crc32(title.encode()) % 10**8})">')
    for s in series:
        x, y = np.asarray(s["x"], float), np.asarray(s["y"], float)
        good = np.isfinite(x) & np.isfinite(y) & ((x > 0) if log_x else True) \
            & ((y > 0) if log_y else True)
        colour = s.get("colour", COLOURS[0])
        if s.get("kind", "line") == "line":
            pts = " ".join(f"{tx(a):.1f},{ty(b):.1f}" for a, b in zip(x[good], y[good]))
            out.append(f'<polyline points="{pts}" fill="none" stroke="{colour}" '
                       f'stroke-width="{s.get("width", 1.4)}"/>')
            continue
        err = s.get("err")
        for i in np.flatnonzero(good):
            cx, cy = tx(x[i]), ty(y[i])
            if err is not None and math.isfinite(err[i]) and err[i] > 0:
                lo, hi = y[i] - err[i], y[i] + err[i]
                if not log_y or lo > 0:
                    out.append(f'<line x1="{cx:.1f}" y1="{ty(lo):.1f}" x2="{cx:.1f}" '
                               f'y2="{ty(hi):.1f}" stroke="{colour}" stroke-width="1"/>')
            out.append(f'<circle cx="{cx:.1f}" cy="{cy:.1f}" r="2.4" fill="none" '
                       f'stroke="{colour}" stroke-width="1.1"/>')
    out.append("</g>")
    labelled = [s for s in series if s.get("label")]
    for i, s in enumerate(labelled):
        y = y1 + 12 + 12 * i
        colour = s.get("colour", COLOURS[0])
        mark = (f'<circle cx="{x1 - 118}" cy="{y - 3}" r="2.4" fill="none" stroke="{colour}"/>'
                if s.get("kind") == "points" else
                f'<line x1="{x1 - 124}" y1="{y - 3}" x2="{x1 - 112}" y2="{y - 3}" '
                f'stroke="{colour}" stroke-width="1.6"/>')
        out.append(f'{mark}<text x="{x1 - 106}" y="{y}" font-size="9">'
                   f'{html.escape(s["label"])}</text>')
    out.append("</svg>")
    return "".join(out)


def _value(p: dict, units: UnitSystem = ENGINEERING) -> str:
    v, s, unit = p["value"], p["std"], p["unit"]
    if v is None:
        return "rigid (∞)"
    scale, shown = _display(unit, units)
    text = f"{v * scale:.5g}"
    if s is None:
        return text + f" {shown}"
    return f"{text} ± {s * scale:.2g} {shown}"


def _display(unit: str, units: UnitSystem = ENGINEERING) -> tuple[float, str]:
    """``(factor, shown unit)`` of an SI ``unit`` in ``units`` (shown = SI × factor)."""
    shown = units.unit(unit)
    return 1.0 / units.size(unit), "" if shown == "-" else shown


def parts_table(fit, compact: bool = False, units: UnitSystem = ENGINEERING) -> str:
    """The parts with their ± and whether the tests identify them, then the combinations;
    ``compact`` (the explorer's sidebar): the meaning as each name's tooltip, not a column."""
    def state_of(name, p):
        if not p["free"]:
            return "fixed (not fitted)"
        if not fit.identifiable[name]:
            return ('<span class="bad" style="color:#b00020">not identifiable from these '
                    'tests</span>')
        rel = "" if not p["std"] or not p["value"] else \
            f" ({100 * p['std'] / abs(p['value']):.2g} %)"
        return ("✓" if compact else "identified") + rel

    def name_cell(name, meaning):
        if compact:
            return f'<td class="l" title="{html.escape(meaning)}">{html.escape(name)}</td>'
        return (f'<td class="l">{html.escape(name)}</td><td class="l">{html.escape(meaning)}'
                "</td>")

    rows = [f"<tr>{name_cell(name, p['meaning'])}<td>{html.escape(_value(p, units))}</td>"
            f'<td class="l">{state_of(name, p)}</td></tr>'
            for name, p in fit.parameters.items()]
    combos = "".join(
        f"<tr>{name_cell(c['name'], c['meaning'])}<td>"
        f"{html.escape(_value({'value': c['value'], 'std': c['std'], 'unit': c['unit']}, units))}"
        f'</td><td class="l">{"✓" if compact and c["identified"] else ""}'
        f'{"" if compact else ("identified" if c["identified"] else "not identified")}'
        f'{"" if c["identified"] or not compact else "not identified"}</td></tr>'
        for c in fit.combinations)
    span = 3 if compact else 4
    head = ('<tr><th class="l">part</th>' + ("" if compact else '<th class="l">meaning</th>')
            + '<th>value ± 1σ</th><th class="l">from these tests</th></tr>')
    return (f'<table class="vr-parts">{head}{"".join(rows)}'
            f'<tr><th class="l" colspan="{span}">combinations</th></tr>{combos}</table>')


def _test_plots(fit) -> list[str]:
    plots = []
    for i, rec in enumerate(fit.records):
        colour = COLOURS[i % len(COLOURS)]
        f = rec.frequency_hz
        grid = np.geomspace(f.min(), f.max(), 120) if f.size > 1 else f
        model = fit.model_stiffness(rec, grid)
        k, std = rec.stiffness, rec.stiffness_std
        eta = k.imag / k.real
        eta_err = std * np.sqrt(1.0 + eta ** 2) / np.abs(k.real)
        title = f"{rec.source} ({rec.label})"
        plots.append(svg_xy(f"{title}: Re k", "frequency f [Hz]", "Re k [N/µm]", [
            {"x": grid, "y": model.real * 1e-6, "colour": colour, "label": "fitted"},
            {"x": f, "y": k.real * 1e-6, "err": std * 1e-6, "kind": "points",
             "colour": "#222", "label": "measured ±1σ"}]))
        plots.append(svg_xy(f"{title}: loss factor", "frequency f [Hz]", "η = Im k/Re k [-]", [
            {"x": grid, "y": model.imag / model.real, "colour": colour},
            {"x": f, "y": eta, "err": eta_err, "kind": "points", "colour": "#222"}]))
    return plots


def _loop_plot(fit, choice: tuple[str, float] | None) -> str:
    rec, dwell = chosen_dwell(fit, choice)
    if dwell is None or dwell.loop is None:
        return '<p class="note">No sampled dwell: the records hold reduced data only.</p>'
    x, force = dwell.loop
    t = np.linspace(0.0, 2.0 * math.pi, 200)
    k = dwell.stiffness
    xe = dwell.amplitude_m * np.cos(t)
    fe = (k * dwell.amplitude_m * np.exp(1j * t)).real
    return svg_xy(f"hysteresis loop: {rec.source}, {dwell.frequency_hz:.4g} Hz",
                  "displacement (dynamic) [µm]", "force (dynamic) [N]", [
                      {"x": x * 1e6, "y": force, "kind": "points", "colour": "#999",
                       "label": "samples (last 2 cycles)"},
                      {"x": xe * 1e6, "y": fe, "colour": COLOURS[1], "width": 1.8,
                       "label": "fitted fundamental"}],
                  log_x=False)


def chosen_dwell(fit, choice: tuple[str, float] | None):
    """The dwell ``(source, frequency)`` names (nearest frequency), else the ring test's
    dwell with the largest loss factor."""
    recs = list(fit.records)
    if choice is not None:
        source, f = choice
        match = [r for r in recs if r.source == source]
        if not match:
            raise ValueError(f"--loop {source}:{f:g}: no record named {source!r}; the records "
                             f"are {', '.join(r.source for r in recs)}")
        rec = match[0]
        return rec, min(rec.dwells, key=lambda d: abs(math.log(d.frequency_hz / f)))
    best = None
    for rec in recs:
        for d in rec.dwells:
            if d.loop is not None and (best is None or d.loss_factor > best[1].loss_factor):
                best = (rec, d)
    return best if best is not None else (recs[0], None)


def quality_table(fit) -> str:
    head = ("<tr><th class='l'>record</th><th>f [Hz]</th><th>Re k [N/µm]</th>"
            "<th>Im k [N/µm]</th><th>± [N/µm]</th><th>η</th><th>L_k [dB]</th>"
            "<th>THD [%]</th><th>SNR [dB]</th><th>cycles</th><th>W/cycle [µJ]</th>"
            "<th>preload [N]</th><th>residual (Re, Im) [σ]</th></tr>")
    rows = []
    for rec, res in zip(fit.records, fit.residuals):
        for d, r in zip(rec.dwells, res["dwells"]):
            def cell(v, fmt):
                return "–" if v is None else format(v, fmt)
            w = d.energy_per_cycle_j
            rows.append(
                f"<tr><td class='l'>{html.escape(rec.source)}</td><td>{d.frequency_hz:.4g}</td>"
                f"<td>{d.stiffness.real * 1e-6:.5g}</td><td>{d.stiffness.imag * 1e-6:.4g}</td>"
                f"<td>{d.stiffness_std * 1e-6:.2g}</td><td>{d.loss_factor:.4f}</td>"
                f"<td>{d.stiffness_level_db:.2f}</td>"
                f"<td>{cell(None if d.distortion is None else 100 * d.distortion, '.2f')}</td>"
                f"<td>{cell(d.snr_db, '.1f')}</td><td>{cell(d.cycles, '.1f')}</td>"
                f"<td>{cell(None if w is None else w * 1e6, '.4g')}</td>"
                f"<td>{cell(d.preload_n, '.1f')}</td>"
                f"<td>{r['normalised_real']:+.2f}, {r['normalised_imag']:+.2f}</td></tr>")
    return f"<table>{head}{''.join(rows)}</table>"


def consequence(fit, design) -> tuple[str, str]:
    """The calibrated ring in the driveline beside the design intent: a table and the force
    transmissibility of both."""
    from vibring_core.study import compute_spectra, ring_spectra

    built = ring_spectra(fit.ring, fit.driveline)
    intent = compute_spectra(design)
    rows = []
    for label, s in (("design intent", intent), ("calibrated prototype", built)):
        m = s.summary
        rows.append(f"<tr><td class='l'>{label}</td><td>{m.peak_ft_db:.2f}</td>"
                    f"<td>{m.peak_ft_frequency_hz:.1f}</td>"
                    f"<td>{s.derived.k_vr_n_n_per_m * 1e-6:.4g}</td>"
                    f"<td>{m.peak_power_mean_w * 1e3:.4g}</td></tr>")
    table = ("<table><tr><th class='l'></th><th>peak FT [dB]</th><th>at [Hz]</th>"
             "<th>ring k_vr [N/µm]</th><th>peak P_mean [mW]</th></tr>" + "".join(rows)
             + "</table>")
    plot = svg_xy("force transmissibility in the driveline", "frequency f [Hz]", "FT [-]", [
        {"x": intent.frequency_hz, "y": np.abs(intent.force_transmissibility),
         "colour": theme.GREY, "label": "design intent"},
        {"x": built.frequency_hz, "y": np.abs(built.force_transmissibility),
         "colour": COLOURS[0], "label": "calibrated prototype"}], log_y=True)
    return table, plot


def test_report_html(fit, design, loop: tuple[str, float] | None = None) -> str:
    """The campaign's page as a standalone HTML document (module docstring)."""
    table, ft_plot = consequence(fit, design)
    notes = "".join(f'<p class="note">{html.escape(n)}</p>' for n in fit.notes)
    records = "".join(
        f"<tr><td class='l'>{html.escape(r.source)}</td><td class='l'>{html.escape(r.label)}"
        f"</td><td>{len(r.dwells)}</td><td class='l'>"
        f"{'sampled' if r.raw else 'reduced'}; scatter "
        f"{'measured' if r.scatter_measured else 'estimated from the fit'}</td></tr>"
        for r in fit.records)
    ring = fit.ring
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>vibring test report: {len(fit.records)} tests</title><style>{CSS}</style></head><body>
<h1>Load-frame campaign: the prototype's parts</h1>
<div class="sub">vibring · the report's model (eqs 20, 42, 44; Table 8's blocking stiffness) fitted
to every dwell at once, weighted by each dwell's scatter · reduced χ² {fit.chi2_reduced:.3g}
· link angle {ring.link_angle:g}°</div>
<h2>Records</h2><table><tr><th class="l">file</th><th class="l">test</th><th>dwells</th>
<th class="l">data</th></tr>{records}</table>
<h2>Parts identified</h2>{parts_table(fit)}{notes}
<h2>What it means for the design</h2>
<p>The calibrated ring ({html.escape(fit.circuit_note)}) in the driveline, beside the design
intent it was built to.</p>{table}
<div class="plots">{ft_plot}{_loop_plot(fit, loop)}</div>
<h2>Measured (points, ±1σ) and fitted (lines)</h2>
<div class="plots">{"".join(_test_plots(fit))}</div>
<h2>Dwell quality</h2>{quality_table(fit)}
</body></html>
"""
