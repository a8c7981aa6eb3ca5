"""Tolerances perturb the ring *as built* (the ring-as-built issue): a κ spread perturbs the
stack's own κ, which the ring sees through its compliant links, with the resistor fixed as
built; each input has its own random stream."""

import math

import numpy as np
import pytest

from vibring_core import Design, compute_spectra, tolerance

#: The issue's example: Table 1's κ 0.72 stack behind Con10b's 49 N/µm links (Table 8).
TABLE8_CON10B = dict(capacitance=1.6e-6, kappa=0.72, link_stiffness=49e6)


def test_a_vanishing_kappa_spread_keeps_the_link_compliance():
    """κ spread 1e-9: the median peak FT fell from 30.49 to 19.75 dB (the κ samples replaced
    κ_eff while k_sc stayed k_sc,eff); now it is the design's own peak."""
    design = Design(**TABLE8_CON10B)
    nominal = compute_spectra(design).summary.peak_ft_db
    r = tolerance(design, {"kappa": ("normal", 1e-9)}, n=50)
    low, median, high = r.percentiles["peak_ft_db"]
    assert median == pytest.approx(nominal, abs=0.01)  # the grid peak against the exact one
    assert high - low < 1e-6


def _built_ring_peaks(design, kappas, capacitances, f):
    """Peak |FT| [dB] of the built ring for each (κ, C), written out from the equations
    (eqs 20, 42, 44, 3-4; model-notes' link compliance) without vibring's spectra code: the
    stack, cage and resistor as Table 10 built them for the nominal design."""
    s = compute_spectra(design)
    d = s.derived
    k_b, f_nb, eta_b = design.k_b, design.f_nb, design.eta_b
    m_s = k_b / (2 * math.pi * f_nb) ** 2
    g = 1.0 / math.tan(math.radians(design.link_angle)) ** 2  # eq 44 = cot²φ
    resistor = d.r_l_ohm  # as built: R_L^max for the nominal C (eq 30)
    k_sc_stack = d.stack_k_sc_n_per_m
    out = []
    w = 2 * math.pi * f
    for kappa, c in zip(kappas, capacitances):
        share = design.link_stiffness / (k_sc_stack + design.link_stiffness)
        kappa_eff, k_sc_eff = kappa * math.sqrt(share), k_sc_stack * share
        x = 1j * w * c * resistor
        h = 1 + kappa_eff**2 / (1 - kappa_eff**2 + 1 / x)  # eq 20
        k_ring = d.k_cage_n_per_m + k_sc_eff * h * g  # eq 42
        k_bc = k_b * (1 + 1j * eta_b)
        k_eff = k_bc * k_ring / (k_bc + k_ring)  # eq 3
        ft = k_eff / (k_eff - w**2 * m_s)  # eq 4
        out.append(20 * np.log10(np.abs(ft).max()))
    return np.array(out)


def test_yield_inputs_agree_with_an_independent_monte_carlo_of_the_built_ring():
    design = Design(**TABLE8_CON10B)
    r = tolerance(design, {"kappa": ("normal", 0.02), "capacitance": ("normal", 0.05)},
                  n=120, seed=7)
    f = np.geomspace(design.f_min, design.f_max, 40_001)
    hand = _built_ring_peaks(design, r.samples["kappa"], r.samples["capacitance"], f)
    np.testing.assert_allclose(r.metrics["peak_ft_db"], hand, atol=0.02)
    assert np.percentile(hand, 50) == pytest.approx(r.percentiles["peak_ft_db"][1], abs=0.02)


def test_samples_do_not_depend_on_the_order_or_company_of_the_spreads():
    design = Design(capacitance=1.6e-6)
    a = tolerance(design, {"kappa": ("normal", 0.02), "capacitance": ("normal", 0.05)},
                  n=200, seed=4)
    b = tolerance(design, {"capacitance": ("normal", 0.05), "kappa": ("normal", 0.02)},
                  n=200, seed=4)
    alone = tolerance(design, {"capacitance": ("normal", 0.05)}, n=200, seed=4)
    np.testing.assert_array_equal(a.samples["kappa"], b.samples["kappa"])
    np.testing.assert_array_equal(a.samples["capacitance"], alone.samples["capacitance"])
    np.testing.assert_array_equal(a.metrics["peak_ft_db"], b.metrics["peak_ft_db"])


def test_a_resonant_shunt_s_yield_and_bands_agree_with_an_independent_monte_carlo():
    """The resonant shunt with compliant links, C and L scattering about their values as
    built (R, L fixed parts; Table 10's stack and cage): each build written out from eqs 20,
    42, 44, 3-4 with z = R + jωL, its peak FT, the 5/50/95 % band across frequency and the
    share below a target, against tolerance() on the same grid."""
    design = Design(capacitance=1.6e-6, shunt="resonant", link_stiffness=200e6)
    s = compute_spectra(design)
    f = np.geomspace(300.0, 2000.0, 6001)
    r = tolerance(design, {"capacitance": ("normal", 0.05), "inductance": ("normal", 0.03)},
                  n=150, seed=3, frequency_hz=f, target_peak_ft_db=17.5)
    d, circuit = s.derived, s.circuit
    share = design.link_stiffness / (d.stack_k_sc_n_per_m + design.link_stiffness)
    kappa, k_sc = design.kappa * math.sqrt(share), d.stack_k_sc_n_per_m * share
    g = 1.0 / math.tan(math.radians(design.link_angle)) ** 2
    m_s = design.k_b / (2 * math.pi * design.f_nb) ** 2
    k_bc = design.k_b * (1 + 1j * design.eta_b)
    w = 2 * math.pi * f
    rows = []
    for c, ell in zip(r.samples["capacitance"], r.samples["inductance"]):
        x = 1j * w * c * (circuit.resistance + 1j * w * ell)
        h = (1 + x) / (1 + (1 - kappa**2) * x)  # eq 20 with the circuit
        k_ring = d.k_cage_n_per_m + k_sc * h * g  # eq 42
        k_eff = k_bc * k_ring / (k_bc + k_ring)  # eq 3
        rows.append(20 * np.log10(np.abs(k_eff / (k_eff - w**2 * m_s))))  # eq 4
    hand = np.array(rows)
    np.testing.assert_allclose(r.metrics["peak_ft_db"], hand.max(axis=1), atol=2e-3)
    np.testing.assert_allclose(r.ft_db_bands, np.percentile(hand, (5, 50, 95), axis=0),
                               atol=1e-9)
    assert r.yield_target <= np.mean(hand.max(axis=1) <= 17.5 + 2e-3)
    assert np.ptp(hand.max(axis=1)) > 0.3  # the resonant shunt's weakness is visible


@pytest.mark.parametrize("shunt", ["resistive", "resonant", "negative_capacitance"])
def test_a_circuit_re_tuned_per_unit_is_the_design_with_that_unit_s_capacitance(shunt):
    """retune=True: each unit's circuit is its rule's on its own parts. With only C
    scattering, a unit is then exactly the design with that C (Table 10's stack and cage do
    not depend on C), so each build's peak equals compute_spectra of that design; fixed as
    built, the same spread scatters the peak (the resonant shunt's weakness)."""
    design = Design(capacitance=1.6e-6, shunt=shunt)
    spread = {"capacitance": ("normal", 0.05)}
    fixed = tolerance(design, spread, n=40, seed=2)
    units = tolerance(design, spread, n=40, seed=2, retune=True)
    for c, peak in zip(units.samples["capacitance"][:8], units.metrics["peak_ft_db"][:8]):
        own = compute_spectra(design.copy(capacitance=float(c))).summary.peak_ft_db
        assert peak == pytest.approx(own, abs=2e-3)  # the grid's peak against the exact one
    assert np.ptp(units.metrics["peak_ft_db"]) < 0.01 < np.ptp(fixed.metrics["peak_ft_db"])


def test_retune_is_refused_where_it_means_nothing():
    with pytest.raises(ValueError, match="retune: re-tuning each unit uses the circuit's rule"):
        tolerance(Design(capacitance=1.6e-6, shunt="resonant", shunt_tuning="optimal"),
                  {"capacitance": ("normal", 0.05)}, n=5, retune=True)
    with pytest.raises(ValueError, match="so its inductance cannot spread as well"):
        tolerance(Design(capacitance=1.6e-6, shunt="resonant"),
                  {"inductance": ("normal", 0.05)}, n=5, retune=True)


def test_the_cli_says_which_circuit_a_tolerance_run_assumed(capsys):
    from app.cli import main

    assert main(["tolerance", "--capacitance", "1.6e-6", "--shunt", "resonant", "--spread",
                 "capacitance=normal:0.05", "--n", "30", "--retune"]) == 0
    import json
    out = json.loads(capsys.readouterr().out)
    assert out["circuit"] == "re-tuned per unit (its rule)"
    p5, p95 = out["percentiles"]["peak_ft_db"]["p5"], out["percentiles"]["peak_ft_db"]["p95"]
    assert p95 - p5 < 0.01
