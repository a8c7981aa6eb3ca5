"""The driveline damping study (Table 10) against the report's findings (Sec. 3.4)."""

import numpy as np
import pytest

from vibring_core import Design, compute_spectra
from vibring_core.study import driveline_spectra, frequency_grid, tune_ring


def _db(x):
    return 20 * np.log10(x)


def test_case1_peak_ft_spread_is_about_13_db(table10_case1):
    peaks = [s.summary.peak_ft_db for s in table10_case1.values()]
    assert peaks[0] > peaks[1] > peaks[2], "more coupling, lower peak"
    assert peaks[0] - peaks[2] == pytest.approx(13.0, abs=1.0)


def test_case1_kappa_07_to_09_raises_ring_loss_peak_270_percent(table10_case1):
    """Sec. 3.4.4 reads "a 270 percent increase"; the ratio of the peaks is 2.7 (eq 31 alone
    gives η^max(0.9)/η^max(0.7) = 2.71), so "270 percent" is read as 270 % of."""
    ratio = (table10_case1[0.9].summary.peak_ring_loss_factor
             / table10_case1[0.7].summary.peak_ring_loss_factor)
    assert ratio == pytest.approx(2.7, abs=0.1)


def test_case1_natural_frequency_on_target_except_kappa_09(table10_case1):
    target = 800.0
    for kappa in (0.5, 0.7):
        assert table10_case1[kappa].summary.peak_ft_frequency_hz == pytest.approx(target, rel=0.01)
    shifted = table10_case1[0.9].summary.peak_ft_frequency_hz / target
    assert 1.02 < shifted < 1.10, "slightly above the target (Sec. 3.4.4)"


def test_case1_ring_loss_factor_is_80_percent_of_stack_at_fn(table10_case1):
    for s in table10_case1.values():
        t = s.tuning
        spectra = driveline_spectra(t.f_n, t, 10.0)
        assert spectra["ring_loss_factor"] / spectra["stack_loss_factor"] == pytest.approx(
            0.8, rel=1e-12)
        assert spectra["ring_loss_factor"] == pytest.approx(s.derived.eta_vr_max, rel=1e-12)


def test_case1_ring_stiffness_equal_at_fn_and_spread_grows_with_kappa(table10_case1):
    k_at_fn = []
    for s in table10_case1.values():
        t = s.tuning
        k_at_fn.append(driveline_spectra(t.f_n, t, 10.0)["ring_stiffness"].real)
    np.testing.assert_allclose(k_at_fn, table10_case1[0.7].derived.k_vr_n_n_per_m, rtol=1e-12)
    low = [s.ring_stiffness.real[0] for s in table10_case1.values()]
    high = [s.ring_stiffness.real[-1] for s in table10_case1.values()]
    assert low[2] == min(low) and high[2] == max(high), "largest κ: lowest DC, highest at f_max"


def test_case1_power_reverses_near_resonance(table10_case1):
    """Sec. 3.4.4: away from resonance more κ makes more power; at the peak, less."""
    p = {k: s.power_mean for k, s in table10_case1.items()}
    f = table10_case1[0.7].frequency_hz
    low = np.searchsorted(f, 100.0)
    assert p[0.9][low] > p[0.7][low] > p[0.5][low]
    peaks = [s.summary.peak_power_mean_w for s in table10_case1.values()]
    assert peaks[0] > peaks[1] > peaks[2]


def test_case2_peak_ft_varies_about_2_db(table10_case2):
    peaks = [s.summary.peak_ft_db for s in table10_case2.values()]
    assert peaks[0] > peaks[1] > peaks[2], "lower α, lower peak"
    assert peaks[0] - peaks[2] == pytest.approx(2.0, abs=0.5)


def test_case2_stack_loss_factor_is_the_same_for_every_alpha(table10_case2):
    spectra = list(table10_case2.values())
    for s in spectra[1:]:
        np.testing.assert_allclose(s.stack_loss_factor, spectra[0].stack_loss_factor, rtol=1e-12)
    ring_peaks = [s.summary.peak_ring_loss_factor for s in spectra]
    assert ring_peaks[0] < ring_peaks[1] < ring_peaks[2]


def test_reduction_against_baseline(table10_default):
    s = table10_default.summary
    assert s.baseline_peak_ft_db == pytest.approx(_db(np.sqrt(1 + 0.01**2) / 0.01), rel=1e-12)
    assert s.ft_reduction_db == pytest.approx(s.baseline_peak_ft_db - s.peak_ft_db, rel=1e-12)
    assert s.ft_reduction_db > 10.0


def test_undamped_baseline_is_unbounded(table10_case1):
    s = table10_case1[0.7].summary
    assert s.baseline_peak_ft_db is None and s.ft_reduction_db is None
    # Outside the band the baseline maximum is finite (at the edge).
    edge = compute_spectra(Design(eta_b=0.0, f_max=900.0)).summary
    assert edge.baseline_peak_ft_db is not None
    assert edge.baseline_peak_ft_frequency_hz == 900.0


@pytest.mark.parametrize("points", [2, 7, 101, 2001, 20001])
def test_summary_does_not_depend_on_points(points, table10_default):
    ref = table10_default.summary
    s = compute_spectra(Design(points=points)).summary
    assert s.peak_ft_db == pytest.approx(ref.peak_ft_db, rel=1e-12)
    assert s.peak_ft_frequency_hz == pytest.approx(ref.peak_ft_frequency_hz, rel=1e-8)
    assert s.peak_ring_loss_factor == pytest.approx(ref.peak_ring_loss_factor, rel=1e-12)
    assert s.peak_ring_loss_factor_frequency_hz == pytest.approx(
        ref.peak_ring_loss_factor_frequency_hz, rel=1e-6)
    assert s.peak_power_mean_w == pytest.approx(ref.peak_power_mean_w, rel=1e-12)


def test_refined_peak_beats_every_grid_point(table10_default):
    s = compute_spectra(Design(points=100_000))
    assert s.summary.peak_ft_db >= np.max(s.force_transmissibility_db) - 1e-12
    assert s.summary.peak_ring_loss_factor >= np.max(s.ring_loss_factor) - 1e-15


def test_grid_is_log_spaced_with_both_ends():
    f = frequency_grid(10.0, 1e4, 2001)
    assert f[0] == 10.0 and f[-1] == 1e4 and f.size == 2001
    np.testing.assert_allclose(np.diff(np.log(f)), np.log(1e3) / 2000, rtol=1e-9)


def test_low_frequency_ft_tends_to_one():
    s = compute_spectra(Design(), frequency_hz=[1e-3, 1e-2])
    np.testing.assert_allclose(np.abs(s.force_transmissibility), 1.0, rtol=1e-6)


def test_energy_balance_at_every_frequency(table10_default):
    """Model-notes: P_mean = ½ ω Im(k~) |F'/k~|²."""
    s = table10_default
    omega = 2 * np.pi * s.frequency_hz
    mechanical = 0.5 * omega * s.stack_stiffness.imag * np.abs(s.stack_force / s.stack_stiffness)**2
    np.testing.assert_allclose(s.power_mean, mechanical, rtol=1e-10)
    np.testing.assert_allclose(s.power_peak, 2 * s.power_mean, rtol=1e-15)


def test_voltage_and_resistance_with_a_capacitance():
    cap = 1.6e-6
    s = compute_spectra(Design(capacitance=cap))
    r = s.derived.r_l_ohm
    assert r == pytest.approx(s.derived.rc_s / cap, rel=1e-14)
    # Mean power from the voltage (eq 15) equals the power from the stack force.
    np.testing.assert_allclose(np.abs(s.stack_voltage) ** 2 / (2 * r), s.power_mean, rtol=1e-10)
    assert s.summary.peak_stack_voltage_v >= np.max(np.abs(s.stack_voltage)) - 1e-12


def test_broadcasting_several_designs_at_once():
    f = frequency_grid(10.0, 1e4, 501)
    kappa = np.array([0.5, 0.7, 0.9])[:, None]
    t = tune_ring(kappa, 0.2, 0.8, 45.0, 1000.0, 1e8, 0.0)
    many = driveline_spectra(f, t, 10.0)
    assert many["force_transmissibility"].shape == (3, 501)
    for i, k in enumerate((0.5, 0.7, 0.9)):
        one = compute_spectra(Design(kappa=k, eta_b=0.0, points=501))
        np.testing.assert_allclose(many["force_transmissibility"][i], one.force_transmissibility,
                                   rtol=1e-13)


def test_link_angle_does_not_change_the_driveline():
    """Sec. 3.2 / Fig. 26: every stack-angle pair with the same ring stiffness has the same FT."""
    ref = compute_spectra(Design(link_angle=45.0))
    for angle in (20.0, 70.0):
        s = compute_spectra(Design(link_angle=angle))
        np.testing.assert_allclose(s.force_transmissibility, ref.force_transmissibility,
                                   rtol=1e-10)
        np.testing.assert_allclose(s.power_mean, ref.power_mean, rtol=1e-10)
        assert s.derived.k_sc_n_per_m != pytest.approx(ref.derived.k_sc_n_per_m)


def test_frequency_validation():
    with pytest.raises(ValueError, match=r"frequency_hz must be in \(0, inf\); got -1"):
        compute_spectra(Design(), frequency_hz=[10.0, -1.0])
    with pytest.raises(ValueError, match=r"frequency_hz must be in \(0, inf\); got nan"):
        compute_spectra(Design(), frequency_hz=[np.nan])
    with pytest.raises(ValueError, match=r"frequency_hz must hold at least one"):
        compute_spectra(Design(), frequency_hz=[])
    with pytest.raises(ValueError, match=r"frequency_hz must be numbers"):
        compute_spectra(Design(), frequency_hz=["a"])
