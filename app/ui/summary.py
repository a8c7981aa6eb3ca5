"""Headline numbers and the design-check table (report Sec. 3.4, Lessons, Table 1)."""

from __future__ import annotations

import html

import panel as pn

from vibring_core.checks import VERDICT_STATUS, Check, verdict
from vibring_core.study import Spectra
from vibring_core.units import ENGINEERING, UnitSystem

from app.ui import theme
from app.ui.series import circuit_text, margin_text, parts_rows, ring_loss_text
from app.ui.widgets import LiveHTML


def headline_html(s: Spectra, units: UnitSystem = ENGINEERING) -> str:
    """The headline numbers as HTML, in ``units``; ``Peak FT: 12.34 dB`` is the CLI's refined
    number."""
    m, d = s.summary, s.derived
    shift = m.peak_ft_frequency_hz / d.f_n_target_hz - 1.0
    if m.ft_reduction_db is None:
        reduction = "Reduction: unbounded baseline (η_b = 0)"
    else:
        reduction = (f"Reduction: {m.ft_reduction_db:.2f} dB "
                     f"(baseline {m.baseline_peak_ft_db:.2f} dB)")
    parts = [
        f'<b class="vr-big" id="peak-ft">Peak FT: {m.peak_ft_db:.2f} dB</b>',
        f"<span>{reduction}</span>",
        f"<span>f_n: {m.peak_ft_frequency_hz:.1f} Hz achieved vs {d.f_n_target_hz:.1f} Hz "
        f"target ({units.fraction(shift, '.1f', signed=True)})</span>",
        f"<span>Peak ring η_vr: {ring_loss_text(m)}</span>",
        f"<span>Peak P_mean: {units.text(m.peak_power_mean_w, 'W')}</span>",
        f"<span>Peak ring force: {m.peak_radial_force_n:.1f} N</span>",
    ]
    if d.kappa_eff is not None:
        parts.append(f"<span>κ_eff through the links: {d.kappa_eff:.3f} (κ {d.stack_kappa:.3f})"
                     "</span>")
    circuit = circuit_text(s, units)
    if circuit is not None:
        parts.append(f"<span>Shunt: {html.escape(circuit)}</span>")
        parts.append(f"<span>Peak stack voltage: {m.peak_stack_voltage_v:.3g} V</span>")
    elif d.r_l_ohm is not None:
        parts.append(f"<span>R_L^max: {d.r_l_ohm:.4g} Ω</span>")
        parts.append(f"<span>Peak stack voltage: {m.peak_stack_voltage_v:.3g} V</span>")
    return '<div class="vr-headline">' + "".join(parts) + "</div>"


def derived_html(s: Spectra, units: UnitSystem = ENGINEERING) -> str:
    """The Table 10 steps 2-5 design numbers, in ``units``."""
    d = s.derived
    k = units.unit("N/m")
    rows = [
        ("m_s", "shaft mass", f"{d.m_s_kg:.4g} kg"),
        ("f_n", "target natural frequency β·f_n,b", f"{d.f_n_target_hz:.1f} Hz"),
        ("k_vr,n", "ring stiffness at f_n", units.text(d.k_vr_n_n_per_m, "N/m")),
        ("k_cage", "cage stiffness α·k_vr,n", units.text(d.k_cage_n_per_m, "N/m")),
        ("G", "eq 44, cot²φ", f"{d.g:.4g}"),
        ("k_sc / k_oc", "stack short / open circuit",
         f"{units.shown(d.k_sc_n_per_m, 'N/m'):.4g} / {units.shown(d.k_oc_n_per_m, 'N/m'):.4g}"
         f" {k}"),
    ]
    # The eq 30-31 numbers are the resistive shunt's: labelled so for the other circuits.
    own = s.circuit is None or s.circuit.shunt == "resistive"
    tag = "" if own else " — resistive shunt's, for comparison"
    rows += [
        ("R_L C", f"shunt time constant (eq 30){tag}", units.text(d.rc_s, "s")),
        ("η^max / η_vr^max", f"eqs 31, 50{tag}", f"{d.eta_max:.4f} / {d.eta_vr_max:.4f}"),
    ]
    if d.kappa_eff is not None:
        rows.insert(5, ("k_sc stack", "before the links (Table 8; κ_eff below)",
                        units.text(d.stack_k_sc_n_per_m, "N/m")))
    if d.r_l_ohm is not None and not own:
        rows.append(("R_L^max", f"load resistance (eq 30){tag}", f"{d.r_l_ohm:.4g} Ω"))
    rows += [(a, b, c) for a, b, c in parts_rows(s, units) if a not in ("k_sc", "k_cage")]
    rows = [(html.escape(a), html.escape(b), html.escape(c)) for a, b, c in rows]
    # Two columns: the symbol with its description under it (wraps), the value with its unit
    # (never wraps): three columns were wider than a plot cell at 1280×800 and the values'
    # units were cut ("2.533 k", "177.8 N/µ"; issue 28 #5).
    body = "".join(f"<tr><td><b>{a}</b> <span class='vr-desc'>{b}</span></td>"
                   f"<td class='vr-value'>{c}</td></tr>" for a, b, c in rows)
    return ('<div style="font-size:13px;font-weight:bold;margin:2px 0 4px">Design numbers '
            '(Table 10 steps 2-5)</div><table class="vr-checks">' + body + "</table>")


def badge(status: str) -> str:
    fg, bg = theme.STATUS_COLOURS[status]
    return (f'<span class="vr-badge vr-{status}" style="color:{fg};background:{bg};'
            f'border:1px solid {fg}">{status}</span>')


def checks_html(checks: list[Check], units: UnitSystem = ENGINEERING) -> str:
    def margin(c: Check) -> str:
        text = margin_text(c, units)
        return f' <span class="vr-margin">{html.escape(text)}</span>' if text else ""

    rows = "".join(
        f'<li data-check="{html.escape(c.id)}">{badge(c.status)} '
        f'<b>{html.escape(c.title)}</b> <span class="vr-id">{html.escape(c.id)}</span>'
        f'{margin(c)}<div class="vr-msg">{html.escape(c.message_in(units))}</div></li>'
        for c in checks)
    counts = {s: sum(c.status == s for c in checks) for s in theme.STATUS_COLOURS}
    tally = " · ".join(f"{n} {s}" for s, n in counts.items() if n)
    overall = verdict(checks)
    status = VERDICT_STATUS[overall]
    fg, bg = theme.STATUS_COLOURS[status]
    return (f'<div class="vr-verdict" id="verdict" style="color:{fg};background:{bg};'
            f'border:1px solid {fg}">Verdict: {overall}</div>'
            f'<div style="font-size:12px;color:#555;margin-bottom:4px">{tally}</div>'
            f'<ul class="vr-check-list">{rows}</ul>')


class SummaryPanel(pn.viewable.Viewer):
    """Headline pane and checks pane; ``update`` only swaps their HTML."""

    def __init__(self, **params):
        super().__init__(**params)
        own = dict(sizing_mode="stretch_width", stylesheets=[theme.CSS])
        self.headline = LiveHTML("", name="headline", margin=(4, 10), **own)
        self.checks = LiveHTML("", name="checks", margin=(0, 10), **own)
        self.derived = LiveHTML("", name="derived", margin=(6, 8, 0, 8), **own)

    def update(self, spectra: Spectra, checks: list[Check],
               units: UnitSystem = ENGINEERING) -> None:
        """Swap the HTML of the panes whose text changed (unchanged panes send nothing)."""
        for pane, text in ((self.headline, headline_html(spectra, units)),
                           (self.checks, checks_html(checks, units)),
                           (self.derived, derived_html(spectra, units))):
            if pane.object != text:
                pane.object = text

    def __panel__(self):
        return pn.Column(self.headline, self.checks, sizing_mode="stretch_width")


def named_table_html(current: Spectra, current_checks: list[Check],
                     named: dict[str, tuple[Spectra, list[Check]]],
                     title: str = "Named designs",
                     units: UnitSystem = ENGINEERING) -> str:
    """The named designs side by side with the current one: headline numbers and their
    differences to the current design (in ``units``), and each verdict (names escaped)."""
    power = units.size("W")
    def row(label, s, checks, delta):
        m, c = s.summary, current.summary
        cells = [html.escape(label), _delta(m.peak_ft_db, c.peak_ft_db, delta, "{:.2f} dB"),
                 "unbounded" if m.ft_reduction_db is None else _delta(
                     m.ft_reduction_db, c.ft_reduction_db, delta, "{:.2f} dB"),
                 _delta(m.peak_ft_frequency_hz, c.peak_ft_frequency_hz, delta, "{:.1f} Hz"),
                 _delta(m.peak_power_mean_w / power, c.peak_power_mean_w / power, delta,
                        "{:.4g} " + units.unit("W")),
                 html.escape(verdict(checks))]
        return "<tr>" + "".join(f"<td>{cell}</td>" for cell in cells) + "</tr>"

    head = ("<tr><th>design</th><th>Peak FT</th><th>reduction</th><th>f_n</th>"
            "<th>P_mean</th><th>verdict</th></tr>")
    rows = [row("this design", current, current_checks, False)]
    rows += [row(name, s, checks, True) for name, (s, checks) in named.items()]
    return ('<div style="font-size:13px;font-weight:bold;margin:2px 0 4px">'
            f'{html.escape(title)} (Δ to this design)</div>'
            '<table class="vr-checks vr-named">' + head
            + "".join(rows) + "</table>")


def _input_text(name: str, value, units: UnitSystem = ENGINEERING) -> str:
    """One input in ``units`` (``"0.72"``, ``"1.6 µF"``, ``"none"``)."""
    from vibring_core import Design

    if isinstance(value, str):
        return value.replace("_", " ")
    return units.text(value, Design.param[name].spec.unit)


def named_inputs_html(current: Spectra, named: dict[str, Spectra],
                      units: UnitSystem = ENGINEERING) -> str:
    """The named designs' *inputs* and parts as built side by side with this design's: only
    the rows where any of them differ, the differing cells bold (names escaped)."""
    from vibring_core import Design

    columns = {"this design": current, **named}
    grid = set(Design.grid_parameters())
    rows = []
    for name in Design.input_parameters():
        if name in grid:
            continue
        values = [s.inputs.get(name) for s in columns.values()]
        if len({repr(v) for v in values}) > 1:
            spec = Design.param[name].spec
            rows.append((spec.symbol, [_input_text(name, v, units) for v in values]))
    parts = [{symbol: value for symbol, _, value in parts_rows(s, units)}
             for s in columns.values()]
    inputs_shown = {label for label, _ in rows}
    for symbol in dict.fromkeys(k for p in parts for k in p):
        values = [p.get(symbol, "—") for p in parts]
        if len(set(values)) > 1 and symbol not in inputs_shown:  # k_bl: an input already
            rows.append((f"{symbol} (as built)", values))
    head = ("<tr><th>input / part</th>" + "".join(f"<th>{html.escape(n)}</th>" for n in columns)
            + "</tr>")
    body = "".join(
        f"<tr><td><b>{html.escape(label)}</b></td>" + "".join(
            f"<td>{'<b>' if v != values[0] else ''}{html.escape(v)}"
            f"{'</b>' if v != values[0] else ''}</td>" for v in values) + "</tr>"
        for label, values in rows)
    if not rows:
        body = f"<tr><td colspan='{len(columns) + 1}'>the same inputs and parts</td></tr>"
    return ('<div style="font-size:13px;font-weight:bold;margin:8px 0 4px">Inputs and parts '
            'side by side (where they differ; bold: unlike this design)</div>'
            '<table class="vr-checks vr-named" id="named-inputs">' + head + body + "</table>")


def named_tables_html(current: Spectra, current_checks: list[Check],
                      named: dict[str, tuple[Spectra, list[Check]]],
                      units: UnitSystem = ENGINEERING) -> str:
    """The named designs beside the current one: their results (:func:`named_table_html`),
    then their inputs and parts (:func:`named_inputs_html`); as the page and the report's
    second page show them."""
    return (named_table_html(current, current_checks, named, units=units)
            + named_inputs_html(current, {n: spectra for n, (spectra, _) in named.items()},
                                units))


def _delta(value, reference, show: bool, fmt: str) -> str:
    text = fmt.format(value)
    if show and reference is not None and value is not None:
        d = value - reference
        text += f" <span style='color:#555'>({'+' if d >= 0 else '−'}{fmt.format(abs(d))})</span>"
    return text
