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
