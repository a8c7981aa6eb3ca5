"""Driveline (eqs 1-4) and Table 10 steps 2-3."""

import numpy as np
import pytest

from vibring_core import driveline

F = np.geomspace(1.0, 1e4, 400)


def test_eq4_baseline_peak_and_limits():
    k_b, f_nb, eta_b = 1e8, 1000.0, 0.02
    m = driveline.shaft_mass(k_b, f_nb)
    assert (2 * np.pi * f_nb) ** 2 * m == pytest.approx(k_b, rel=1e-14)
    kb = driveline.complex_spring(k_b, eta_b)
    ft = driveline.force_transmissibility(np.array([1e-3, f_nb]), m, kb)
    assert ft[0] == pytest.approx(1.0, rel=1e-9)
    assert abs(ft[1]) == pytest.approx(np.sqrt(1 + eta_b**2) / eta_b, rel=1e-12)


def test_eq3_series_is_softer_than_either():
    kb = driveline.complex_spring(1e8, 0.0)
    kvr = driveline.complex_spring(np.geomspace(1e6, 1e10, 9), 0.0)
    keff = driveline.series_stiffness(kb, kvr)
    assert np.all(keff.real < np.minimum(kb.real, kvr.real))


@pytest.mark.parametrize("beta", [0.3, 0.8, 0.95])
def test_table10_step3_shifts_the_undamped_natural_frequency(beta):
    k_b, f_nb = 1e8, 1000.0
    m = driveline.shaft_mass(k_b, f_nb)
    k_vr = driveline.ring_stiffness_for_shift(k_b, beta)
    k_eff = driveline.series_stiffness(k_b, k_vr)
    assert np.sqrt(k_eff / m) / (2 * np.pi) == pytest.approx(beta * f_nb, rel=1e-12)


def test_dynamic_compliance_times_stiffness_is_ft():
    m, keff = 2.5, driveline.complex_spring(6e7, 0.1)
    np.testing.assert_allclose(driveline.dynamic_compliance(F, m, keff) * keff,
                               driveline.force_transmissibility(F, m, keff), rtol=1e-14)
