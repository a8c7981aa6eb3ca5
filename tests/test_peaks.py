"""Exact summary peaks: closed forms, the rational form of Table 10 and the numeric fallback."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vibring_core import Design, cage, compute_spectra, stack
from vibring_core.peaks import rational_maximum, refine_maxima
from vibring_core.peaks import horner
from vibring_core.study import (baseline_on_grid, peak_quantities,
                                response_polynomials, driveline_spectra, frequency_grid)

from test_properties import SETTINGS, designs


# -- rational_maximum ----------------------------------------------------------------------------
def test_rational_maximum_finds_the_vertex_to_rounding():
    # x / (1 + x²) peaks at x = 1 with 1/2.
    x = rational_maximum([0.0, 1.0], [1.0, 1j], 0.8, 0.5, 2.0)  # |1 + jx|² = 1 + x²
    assert x == pytest.approx(1.0, rel=1e-15)


def test_rational_maximum_refuses_a_minimum():
    # (1 + x²) / 1 has a minimum at 0: Newton's slope is positive there.
    assert rational_maximum([1.0, 0.0, 1.0], [1.0 + 0j], 0.1, -1.0, 1.0) is None


def test_rational_maximum_refuses_to_leave_the_bracket():
    # The maximum at 1 is outside [0.5, 0.6]: the caller must search numerically.
    assert rational_maximum([0.0, 1.0], [1.0, 1j], 0.55, 0.5, 0.6) is None


# -- the rational form of Table 10 steps 6-8 -----------------------------------------------------
@settings(SETTINGS)
@given(designs, st.floats(0.05, 20.0))
def test_response_polynomials_reproduce_the_equation_chain(design, u):
    """|FT| and |P_L|/2 from the polynomials equal eqs 3-4, 15, 20, 42, 53 evaluated in turn."""
    s = compute_spectra(design)
    t = s.tuning
    d, p, q = response_polynomials(t)
    f = u / (2.0 * math.pi * float(t.rc))
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        ft, power = peak_quantities(np.array([f]), t, s.inputs["f_in"])
    kb2 = abs(complex(t.k_b_complex)) ** 2
    c = horner(d, u)
    den = abs(c) ** 2
    if not (np.isfinite(ft[0]) and np.isfinite(power[0]) and den > 0.0):
        return  # an overflowing corner of the design space: nothing to compare
    # Near a lightly damped resonance D(u) is a small difference of large terms in either form:
    # rounding is amplified by their ratio to |D|.
    cond = sum(abs(x) * u**n for n, x in enumerate(d)) / abs(c)
    rel = 1e-9 + 1e-14 * cond
    assert math.sqrt(kb2 * horner([p * p, 0.0, q * q], u) / den) == pytest.approx(ft[0],
                                                                                   rel=rel)
    factor = (0.5 * float(t.kappa) ** 2 * (s.inputs["f_in"] * float(t.tan_phi)) ** 2 * kb2
              * float(t.g) ** 2 * float(t.k_sc) / float(t.rc))
    assert factor * u * u / den == pytest.approx(power[0], rel=2 * rel)


@settings(SETTINGS)
@given(designs)
def test_exact_peaks_agree_with_the_dense_numerical_search(design):
    s = compute_spectra(design)
    t, m = s.tuning, s.summary
    band = (s.inputs["f_min"], s.inputs["f_max"])

    def evaluate(f, which):
        rows = peak_quantities(f, t, s.inputs["f_in"])
        return np.array([rows[q][r] for r, q in enumerate(which)])

    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        f_num, v_num = refine_maxima(evaluate, *band, 2)
    if not all(np.isfinite(v_num)):
        return
    # Rounding near the peak is amplified by the ratio of D's terms to |D| (see above).
    d, _, _ = response_polynomials(t)
    u = 2.0 * math.pi * float(t.rc) * m.peak_ft_frequency_hz
    c = abs(horner(d, u))
    rel = 1e-9 + 1e-14 * (sum(abs(x) * u**n for n, x in enumerate(d)) / c if c else math.inf)
    # The exact maximum is never below the best the dense search found ...
    assert v_num[0] <= 10 ** (m.peak_ft_db / 20) * (1 + rel)
    assert v_num[1] <= m.peak_power_mean_w * (1 + 2 * rel)
    # ... and it is attained: the spectra evaluated at the reported frequencies give the
    # reported values. (The dense search itself is only a lower bound: it stops at a spacing
    # of RESOLUTION × the peak's width, and it takes a band edge for a peak just inside it,
    # where the exact path now finds the stationary point.)
    at = peak_quantities(np.array([m.peak_ft_frequency_hz]), t, s.inputs["f_in"])[0][0]
    assert at == pytest.approx(10 ** (m.peak_ft_db / 20), rel=rel)
    at = peak_quantities(np.array([m.peak_power_mean_frequency_hz]), t, s.inputs["f_in"])[1][0]
    assert at == pytest.approx(m.peak_power_mean_w, rel=2 * rel)
    assert band[0] <= m.peak_ft_frequency_hz <= band[1]


def test_band_edge_maximum_uses_the_numerical_fallback():
    """Below the resonance |FT| rises to the band's top edge: there is no stationary point, the
    Newton search gives up and the dense search returns the edge."""
    s = compute_spectra(Design(f_max=500.0))
    assert s.summary.peak_ft_frequency_hz == pytest.approx(500.0, rel=1e-14)
    assert s.summary.peak_ft_db == pytest.approx(s.force_transmissibility_db[-1], abs=1e-12)


def test_voltage_peaks_with_the_power():
    """|V|² = R_L |P_L| for a resistive shunt: the same frequency, and the level follows."""
    s = compute_spectra(Design(capacitance=1.6e-6))
    m = s.summary
    assert m.peak_stack_voltage_frequency_hz == m.peak_power_mean_frequency_hz
    grid_max = np.abs(s.stack_voltage).max()
    assert grid_max <= m.peak_stack_voltage_v <= grid_max * 1.01  # a 2001-point grid's miss
    assert m.peak_stack_voltage_v == pytest.approx(
        math.sqrt(2.0 * s.derived.r_l_ohm * m.peak_power_mean_w), rel=1e-14)


# -- ring loss factor in closed form -------------------------------------------------------------
def test_ring_loss_factor_peak_without_cage_is_eqs_30_31():
    kappa, rc = 0.7, 2.786e-4
    f, eta = cage.ring_loss_factor_peak(0.0, 1e8, 1.0, kappa, rc, 1.0, 1e5)
    assert eta == pytest.approx(stack.max_loss_factor(kappa), rel=1e-14)
    assert f == pytest.approx(1.0 / (2 * math.pi * rc * math.sqrt(1 - kappa**2)), rel=1e-14)


@settings(SETTINGS)
@given(designs)
def test_ring_loss_factor_peak_bounds_a_fine_grid(design):
    s = compute_spectra(design)
    t = s.tuning
    band = (s.inputs["f_min"], s.inputs["f_max"])
    fine = np.geomspace(*band, 20001)
    eta = driveline_spectra(fine, t, 1.0, baseline=False)["ring_loss_factor"]
    top = float(eta.max())
    assert s.summary.peak_ring_loss_factor >= top * (1 - 1e-12)
    assert s.summary.peak_ring_loss_factor == pytest.approx(top, rel=1e-6)


# -- reused baseline -----------------------------------------------------------------------------
def test_reused_baseline_is_the_computed_one_and_read_only():
    d = Design(kappa=0.6, f_nb=1234.0, eta_b=0.02)
    s = compute_spectra(d)
    fresh = driveline_spectra(s.frequency_hz, s.tuning, d.f_in)
    np.testing.assert_array_equal(s.baseline_dynamic_compliance,
                                  fresh["baseline_dynamic_compliance"])
    np.testing.assert_array_equal(s.baseline_force_transmissibility,
                                  fresh["baseline_force_transmissibility"])
    with pytest.raises(ValueError, match="read-only"):
        s.baseline_force_transmissibility[0] = 0.0
    other = compute_spectra(Design(kappa=0.6, f_nb=1300.0, eta_b=0.02))
    assert not np.array_equal(other.baseline_force_transmissibility,
                              s.baseline_force_transmissibility)


def test_baseline_cache_is_keyed_on_the_driveline_only():
    baseline_on_grid.cache_clear()
    compute_spectra(Design(kappa=0.5))
    compute_spectra(Design(kappa=0.9, alpha=0.1, link_angle=30.0))
    info = baseline_on_grid.cache_info()
    assert (info.hits, info.misses) == (1, 1)
    grid = frequency_grid(10.0, 10_000.0, 2001)
    assert baseline_on_grid(10.0, 10_000.0, 2001, 1000.0, 1e8, 0.01)[0].shape == grid.shape


def test_a_newton_step_where_there_is_no_maximum_is_not_taken():
    """A zero numerator (no response at all) has slope 0: no step, no 0/0 (a CI run found it
    at the corner of the declared ranges)."""
    import math

    import numpy as np

    from vibring_core.peaks import ratio_newton_step

    slope, step = ratio_newton_step((np.float64(0.0), 0.0, 0.0), (1e-8 + 0j, 4e-6 + 0j, 1e-3 + 0j))
    assert slope == 0.0 and math.isnan(step)
    slopes, steps = ratio_newton_step((np.zeros(2), np.zeros(2), np.zeros(2)),
                                      (np.ones(2) + 0j, np.ones(2) + 0j, np.ones(2) + 0j))
    assert np.all(slopes == 0.0) and np.all(np.isnan(steps))
    assert rational_maximum([0.0, 0.0, 0.0], [1e-8 + 0j, 4e-6 + 0j, 1e-3 + 0j], 1.0, 0.5,
                            2.0) is None
