"""Shunt circuits on the report's hardware (model-notes, "Shunt circuits and link compliance"):
each formula against an independent evaluation, the optimum against a dense search, and the
resistive results unchanged."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vibring_core import Design, compute_spectra, shunt, stack
from vibring_core.checks import design_checks, verdict
from vibring_core.circuit import (Circuit, circuit_polynomials, mode_coupling, peak_ft_db,
                                  rule_circuit)
from vibring_core.study import driveline_spectra, tune_ring
from vibring_core.tuning import nelder_mead


@pytest.fixture(scope="module")
def table10_case1_kappa07():
    """Table 10 case 1, κ = 0.7 of 0.5/0.7/0.9, α 0.2, η_b 0, with C = 1.6 µF."""
    return dict(kappa=0.7, alpha=0.2, eta_b=0.0, capacitance=1.6e-6)


def _ring(d: Design):
    p = d.validate()
    return tune_ring(p["kappa"], p["alpha"], p["beta"], p["link_angle"], p["f_nb"], p["k_b"],
                     p["eta_b"])


def test_modal_coupling_is_diluted_by_cage_and_bearing(table10_case1_kappa07):
    """The notes' figure: κ = 0.7, α = 0.2 gives K ≈ 0.46, not κ/sqrt(1−κ²) = 0.98."""
    t = _ring(Design(**table10_case1_kappa07))
    w_sc, w_oc, k = mode_coupling(t)
    assert k == pytest.approx(0.46, abs=0.005)
    assert 0.7 / math.sqrt(1 - 0.49) == pytest.approx(0.98, abs=0.005)
    # Independently: the mode's stiffness with H = 1 and H = 1/(1−κ²), by eq 42 and eq 3.
    for h, w in ((1.0, w_sc), (1.0 / (1.0 - 0.49), w_oc)):
        k_vr = float(t.k_cage) + float(t.k_sc) * h * float(t.g)
        k_b = 1e8
        assert w == pytest.approx(math.sqrt(k_b * k_vr / (k_b + k_vr) / float(t.m_s)),
                                  rel=1e-12)


def test_a_bare_stack_has_the_clamped_capacitance(table10_case1_kappa07):
    """For a bare stack (no cage, rigid bearing) 1/(1+K²) = 1 − κ²: C_p = C(1−κ²)."""
    w_sc, w_oc = shunt.modal_frequencies(1e30, 1.0, 0.0, 1e8, 1.0, 0.7)
    k = shunt.modal_coupling(w_sc, w_oc)
    assert 1.0 / (1.0 + k * k) == pytest.approx(1.0 - 0.49, rel=1e-9)


def test_the_resonant_rule_against_its_published_closed_form(table10_case1_kappa07):
    d = Design(**table10_case1_kappa07, shunt="resonant")
    t = _ring(d)
    w_sc, w_oc, k = mode_coupling(t)
    c = 1.6e-6
    r, ell = shunt.resonant_rule(c, w_sc, w_oc)
    c_p = c / (1 + k * k)
    assert 1.0 / math.sqrt(ell * c_p) == pytest.approx(w_oc, rel=1e-12)  # tuned to ω_oc
    assert ell == pytest.approx(1.0 / (c * w_sc**2), rel=1e-12)
    assert r * c_p * w_oc == pytest.approx(math.sqrt(1.5) * k, rel=1e-12)  # Thomas et al.
    s = compute_spectra(d)
    assert (s.summary.shunt_resistance_ohm, s.summary.shunt_inductance_h) == pytest.approx(
        (r, ell), rel=1e-12)


def test_negative_capacitance_raises_the_coupling_as_the_notes_say():
    kappa, c = 0.7, 1.2
    expected = math.sqrt(kappa**2 * c / (c - 1 + kappa**2))
    assert shunt.negative_capacitance_coupling(kappa, c) == pytest.approx(expected, rel=1e-12)
    # Independently, from eq 20 with z_L = R − 1/(jωC_n): the stiffness ratio between an open
    # (R → ∞) and a shorted (R = 0) resistor is 1/(1 − κ_eff²).
    h_short = stack.stiffness_factor(kappa, 100.0, 1e-6, shunt.shunt_impedance(
        "negative_capacitance", 100.0, 1e-9, negative_capacitance=c * 1e-6))
    h_open = stack.stiffness_factor(kappa, 100.0, 1e-6, shunt.shunt_impedance(
        "negative_capacitance", 100.0, 1e15, negative_capacitance=c * 1e-6))
    assert 1.0 - (h_short / h_open).real == pytest.approx(expected**2, rel=1e-6)


def test_negative_capacitance_rule_maximises_the_loss_factor_at_f_n():
    kappa, c_stack, f_n = 0.7, 1.6e-6, 800.0
    r, cn = shunt.negative_capacitance_rule(kappa, c_stack, f_n)
    assert cn == pytest.approx(1.2 * c_stack)

    def eta(resistance):
        z = shunt.shunt_impedance("negative_capacitance", f_n, resistance,
                                  negative_capacitance=cn)
        h = stack.stiffness_factor(kappa, f_n, c_stack, z)
        return h.imag / h.real

    around = eta(r * np.array([0.97, 1.0, 1.03]))
    assert around[1] > around[0] and around[1] > around[2]


@pytest.mark.parametrize("kind", shunt.SHUNTS)
def test_the_polynomial_form_equals_the_spectra(kind, table10_case1_kappa07):
    """FT, |P_L|/2 and |V| from the circuit's polynomials equal the driveline spectra."""
    d = Design(**{**table10_case1_kappa07, "eta_b": 0.02}, shunt=kind, f_in=7.0)
    t = _ring(d)
    circuit = rule_circuit(kind, t, 1.6e-6)
    f = np.geomspace(50.0, 5000.0, 301)
    s = driveline_spectra(f, t, 7.0, 1.6e-6, load_impedance=circuit.impedance(f))
    polys = circuit_polynomials(t, 1.6e-6, circuit, 7.0)
    u = polys.scale * f
    den = np.abs(np.polynomial.polynomial.polyval(u, polys.den)) ** 2
    for num, expected in ((polys.ft_num, np.abs(s["force_transmissibility"]) ** 2),
                          (polys.power_num, s["power_mean"]),
                          (polys.voltage_num, np.abs(s["stack_voltage"]) ** 2)):
        got = np.polynomial.polynomial.polyval(u, num) / den
        np.testing.assert_allclose(got, expected, rtol=1e-9)


@pytest.mark.parametrize("kind", shunt.SHUNTS)
def test_peaks_are_exact_not_the_grid(kind, table10_case1_kappa07):
    d = Design(**table10_case1_kappa07, shunt=kind)
    m = compute_spectra(d).summary
    fine = compute_spectra(d.copy(points=100_000))
    assert m.peak_ft_db >= 20 * np.log10(np.abs(fine.force_transmissibility)).max() - 1e-9
    assert m.peak_ft_db == pytest.approx(compute_spectra(d.copy(points=11)).summary.peak_ft_db,
                                         abs=1e-9)
    assert m.peak_power_mean_w >= fine.power_mean.max() * (1 - 1e-12)
    assert m.peak_power_mean_w == pytest.approx(fine.power_mean.max(), rel=1e-6)
    assert m.peak_stack_voltage_v == pytest.approx(np.abs(fine.stack_voltage).max(), rel=1e-6)


def test_the_resistive_circuit_path_reproduces_the_report_design(table10_case1_kappa07):
    """A resistor given by hand at R_L^max goes through the circuit path and lands on the
    report's numbers (and those are unchanged: the golden data test holds them)."""
    report = compute_spectra(Design(**table10_case1_kappa07))
    manual = compute_spectra(Design(**table10_case1_kappa07, shunt_tuning="manual",
                                    resistance=report.derived.r_l_ohm))
    assert manual.circuit is not None and report.circuit is None
    for name in ("peak_ft_db", "peak_ft_frequency_hz", "peak_power_mean_w",
                 "peak_stack_voltage_v", "peak_ring_loss_factor"):
        assert getattr(manual.summary, name) == pytest.approx(getattr(report.summary, name),
                                                              rel=1e-7), name
    np.testing.assert_allclose(manual.force_transmissibility, report.force_transmissibility,
                               rtol=1e-10)
    assert "shunt_resistance_ohm" not in report.summary.to_dict()


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["resonant", "negative_capacitance", "resistive"])
def test_optimal_is_the_least_peak_over_the_circuit_values(kind, table10_case1_kappa07):
    """A dense 2-D (or 1-D) search around the optimum finds nothing lower by 0.01 dB."""
    d = Design(**table10_case1_kappa07, shunt=kind, shunt_tuning="optimal")
    s = compute_spectra(d)
    t, band = _ring(d), (10.0, 10_000.0)
    best = s.summary.peak_ft_db
    rule = compute_spectra(d.copy(shunt_tuning="rule")).summary.peak_ft_db
    assert best <= rule + 1e-9
    c = s.circuit
    span = np.geomspace(0.8, 1.25, 41)
    if kind == "resistive":
        grid = [c.with_values((c.resistance * a,)) for a in span]
    elif kind == "resonant":
        grid = [c.with_values((c.resistance * a, c.inductance * b)) for a in span for b in
                np.geomspace(0.97, 1.03, 41)]
    else:  # keep the optimiser's stability margin
        low = 1.6e-6 * (1 + shunt.NEGATIVE_CAPACITANCE_MIN_MARGIN)
        grid = [c.with_values((c.resistance * a, max(c.negative_capacitance * b, low)))
                for a in span for b in np.geomspace(0.98, 1.1, 41)]
    dense = min(peak_ft_db(t, 1.6e-6, g, band) for g in grid)
    assert dense >= best - 0.01, (dense, best)
    assert all(check.status != "fail" for check in design_checks(d, s)
               if check.id in ("negative_capacitance_stability",))


def test_the_rules_land_within_half_a_db_of_the_resonant_optimum(table10_case1_kappa07):
    d = Design(**table10_case1_kappa07, shunt="resonant")
    rule = compute_spectra(d).summary.peak_ft_db
    best = compute_spectra(d.copy(shunt_tuning="optimal")).summary.peak_ft_db
    assert 0.0 <= rule - best <= 0.5


@pytest.mark.parametrize("kappa", [0.5, 0.7, 0.9])
def test_table10_case1_with_each_shunt_resonant_and_nc_beat_the_resistor(kappa):
    base = dict(kappa=kappa, alpha=0.2, eta_b=0.0, capacitance=1.6e-6, shunt_tuning="optimal")
    peaks = {kind: compute_spectra(Design(**base, shunt=kind)).summary.peak_ft_db
             for kind in shunt.SHUNTS}
    assert peaks["resonant"] < peaks["resistive"]
    assert peaks["negative_capacitance"] < peaks["resistive"]


def test_the_circuits_need_the_capacitance_and_their_values():
    with pytest.raises(ValueError, match=r"^capacitance is needed by the resonant shunt: give "
                                         r"the stack capacitance C in \[1e-12, 1\] F; got None$"):
        compute_spectra(Design(shunt="resonant"))
    with pytest.raises(ValueError, match=r"^capacitance is needed by optimal tuning"):
        compute_spectra(Design(shunt_tuning="optimal"))
    with pytest.raises(ValueError, match=r"^inductance is needed by manual tuning of the "
                                         r"resonant shunt: give it in \[1e-09, 1e\+06\] H; "
                                         r"got None$"):
        Design(shunt="resonant", shunt_tuning="manual", capacitance=1e-6,
               resistance=10.0).validate()
    with pytest.raises(ValueError, match=r"^resistance is needed by manual tuning"):
        Design(shunt_tuning="manual", capacitance=1e-6).validate()
    # The ring's own limit C₀/C = 0.878 (κ 0.7, α 0.2), not the bare stack's c = 1.
    with pytest.raises(ValueError, match=r"^negative_capacitance must be greater than "
                                         r"C₀ = 0\.8781·C = 8\.781e-07 F, in \(8\.781e-07, 1\] F: "
                                         r"c = C_n/C = 0\.85 is past the stability limit"):
        Design(shunt="negative_capacitance", shunt_tuning="manual", capacitance=1e-6,
               resistance=10.0, negative_capacitance=0.85e-6).validate()
    with pytest.raises(ValueError, match=r"^shunt must be one of 'resistive', 'resonant', "
                                         r"'negative_capacitance'; got 'RL'$"):
        Design(shunt="RL")
    with pytest.raises(ValueError, match=r"^shunt_tuning must be one of 'rule', 'optimal', "
                                         r"'manual'; got 3$"):
        Design(shunt_tuning=3)


def test_negative_capacitance_checks_say_the_margin(table10_case1_kappa07):
    # The limit of this ring is C₀/C = 0.878: c = 0.92 is 4.8 % above it.
    near = Design(**table10_case1_kappa07, shunt="negative_capacitance", shunt_tuning="manual",
                  resistance=50.0, negative_capacitance=0.92 * 1.6e-6)
    checks = {c.id: c for c in design_checks(near)}
    nc = checks["negative_capacitance_stability"]
    assert nc.status == "warn" and nc.value == pytest.approx(0.92)
    assert "c = C_n/C = 0.920 against this ring's stability limit C₀/C = 0.878" in nc.message
    assert "needs a supply" in nc.message
    far = near.copy(negative_capacitance=2.4e-6)
    assert {c.id: c for c in design_checks(far)}["negative_capacitance_stability"].status == \
        "pass"
    # Hand-built spectra past the limit fail it (Design refuses such a circuit).
    s = compute_spectra(far)
    past = type(s)(**{**s.__dict__, "circuit": Circuit("negative_capacitance", "manual", 50.0,
                                                       negative_capacitance=1.35e-6)})
    fail = {c.id: c for c in design_checks(far, past)}["negative_capacitance_stability"]
    assert fail.status == "fail" and verdict([fail]) == "not sound"


def test_a_large_inductance_needs_a_synthetic_inductor():
    small_c = Design(shunt="resonant", capacitance=1e-8)  # L = 1/(C ω_sc²) grows as C shrinks
    check = {c.id: c for c in design_checks(small_c)}["inductor_buildability"]
    assert check.value > 1.0 and check.status == "warn" and "synthetic" in check.message
    ok = {c.id: c for c in design_checks(small_c.copy(capacitance=1.6e-6))}
    assert ok["inductor_buildability"].status == "pass"


def test_nelder_mead_finds_a_known_minimum():
    x, value, used = nelder_mead(lambda v: (v[0] - 1.0) ** 2 + 10 * (v[1] + 2.0) ** 2,
                                 [0.0, 0.0])
    assert x == pytest.approx([1.0, -2.0], abs=1e-6) and value < 1e-10 and used < 2000


@settings(max_examples=40, deadline=None)
@given(kappa=st.floats(0.3, 0.95), alpha=st.floats(0.0, 0.6), eta_b=st.floats(0.0, 0.1),
       kind=st.sampled_from(["resistive", "resonant"]), scale=st.floats(0.3, 3.0))
def test_passive_circuits_only_absorb_power(kappa, alpha, eta_b, kind, scale):
    """Passivity of the resistor and the R-L (not of the active negative capacitance): the
    stack's loss factor is never negative and the mean power never below zero."""
    base = Design(kappa=kappa, alpha=alpha, eta_b=eta_b, capacitance=1.6e-6, shunt=kind)
    rule = rule_circuit(kind, _ring(base), 1.6e-6)
    values = tuple(v * scale for v in rule.values())
    names = ("resistance", "inductance")[:len(values)]
    s = compute_spectra(base.copy(shunt_tuning="manual", **dict(zip(names, values))))
    assert np.all(s.stack_stiffness.imag >= 0.0)
    assert np.all(s.power_mean >= 0.0)
    h = s.stack_stiffness / s.derived.k_sc_n_per_m
    if kind == "resistive":  # between short and open circuit
        assert np.all(h.real >= 1.0 - 1e-9) and np.all(h.real <= 1.0 / (1 - kappa**2) + 1e-9)
    assert math.isfinite(s.summary.peak_ft_db)


def test_negative_capacitance_is_active_it_softens_the_stack_below_short_circuit():
    """A passive shunt keeps the stack between short and open circuit, 1 ≤ Re H ≤ 1/(1−κ²)
    (the passivity property tests that for the resistor and the R-L); the active −C_n takes
    it below its short-circuit stiffness, which no passive circuit can."""
    d = Design(kappa=0.7, capacitance=1.6e-6, shunt="negative_capacitance",
               shunt_tuning="manual", resistance=5.0, negative_capacitance=1.7e-6)
    s = compute_spectra(d)
    h = s.stack_stiffness / s.derived.k_sc_n_per_m
    assert h.real.min() < 0.5
    passive = compute_spectra(d.copy(shunt="resistive", resistance=5.0,
                                     negative_capacitance=None))
    h_passive = passive.stack_stiffness / passive.derived.k_sc_n_per_m
    assert np.all(h_passive.real >= 1.0 - 1e-12)
    assert np.all(h_passive.real <= 1.0 / (1.0 - 0.49) + 1e-12)
