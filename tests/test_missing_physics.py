"""The report's missing physics: link compliance (Table 8) and step 3 solved with damping."""

import math

import numpy as np
import pytest

from vibring_core import Design, cage, compute_spectra, driveline, stack
from vibring_core.tuning import optimal_circuit


@pytest.fixture
def table8_con10b():
    """Table 8: Con10b links 49 N/µm against the Table 1 stack's 68 N/µm, κ = 0.72."""
    return dict(kappa=0.72, k_sc=68e6, link_stiffness=49e6)


def test_link_compliance_equals_the_series_spring_on_both_stiffnesses(table8_con10b):
    k, k_sc, k_bl = table8_con10b.values()
    kappa_eff, k_sc_eff = cage.link_compliance(k, k_sc, k_bl)
    series = lambda a, b: a * b / (a + b)  # noqa: E731 - the independent route
    k_oc = k_sc / (1 - k**2)
    assert k_sc_eff == pytest.approx(series(k_sc, k_bl), rel=1e-12)
    assert kappa_eff == pytest.approx(math.sqrt(1 - series(k_sc, k_bl) / series(k_oc, k_bl)),
                                      rel=1e-12)
    # The notes' figures: κ_eff ≈ 0.47 and η^max ≈ 0.12 instead of 0.37.
    assert kappa_eff == pytest.approx(0.47, abs=0.005)
    assert stack.max_loss_factor(kappa_eff) == pytest.approx(0.12, abs=0.005)
    assert stack.max_loss_factor(k) == pytest.approx(0.37, abs=0.005)
    assert cage.link_compliance(k, k_sc, np.inf) == pytest.approx((k, k_sc))


def test_compliant_links_soften_the_ring_as_built():
    rigid = compute_spectra(Design(kappa=0.72))
    soft = compute_spectra(Design(kappa=0.72, link_stiffness=49e6))
    d = soft.derived
    assert d.stack_kappa == 0.72 and d.stack_k_sc_n_per_m == pytest.approx(
        rigid.derived.k_sc_n_per_m)
    expected, k_sc_eff = cage.link_compliance(0.72, rigid.derived.k_sc_n_per_m, 49e6)
    assert d.kappa_eff == pytest.approx(expected) and d.k_sc_n_per_m == pytest.approx(k_sc_eff)
    assert d.eta_max == pytest.approx(stack.max_loss_factor(expected))
    assert soft.summary.peak_ft_frequency_hz < rigid.summary.peak_ft_frequency_hz
    assert soft.summary.peak_ft_db > rigid.summary.peak_ft_db
    assert "kappa_eff" not in rigid.derived.to_dict()  # the report's design is unchanged
    with pytest.raises(ValueError, match=r"^link_stiffness must be in \[1000, 1e\+13\]; "
                                         r"got -1$"):
        Design(link_stiffness=-1.0)


@pytest.fixture
def table10_case1_kappa09():
    """Table 10 case 1's κ = 0.9 design (α 0.2, β 0.8, φ 45°, η_b 0)."""
    return dict(kappa=0.9, alpha=0.2, beta=0.8, link_angle=45.0, eta_b=0.0)


def test_complex_step3_puts_a_damped_ring_on_target(table10_case1_kappa09):
    """κ = 0.9 of case 1: +6 % from target with the report's undamped formula, +0.5 % with
    the complex stiffnesses."""
    base = table10_case1_kappa09
    report = compute_spectra(Design(**base))
    complex_ = compute_spectra(Design(**base, frequency_tuning="complex"))
    shift = lambda s: s.summary.peak_ft_frequency_hz / s.derived.f_n_target_hz - 1  # noqa: E731
    assert shift(report) == pytest.approx(0.06, abs=0.005)
    assert abs(shift(complex_)) < 0.006
    assert compute_spectra(Design(**base, frequency_tuning="report")).summary == report.summary


def test_complex_step3_solves_its_equation():
    """The real part of the series stiffness (eq 3) at f_n equals β² k_b."""
    k_b, beta, eta_b, eta_vr = 1e8, 0.8, 0.02, 0.3
    k_vr = driveline.ring_stiffness_for_shift_complex(k_b, beta, eta_b, eta_vr)
    series = driveline.series_stiffness(k_b * (1 + 1j * eta_b), k_vr * (1 + 1j * eta_vr))
    assert series.real == pytest.approx(beta**2 * k_b, rel=1e-12)
    # Undamped, it is the report's formula; heavily damped, still a root (and it broadcasts).
    assert driveline.ring_stiffness_for_shift_complex(k_b, beta, 0.0, 0.0) == pytest.approx(
        driveline.ring_stiffness_for_shift(k_b, beta), rel=1e-12)
    betas, etas = np.array([0.3, 0.8, 0.999]), np.array([[0.0], [1.0], [50.0]])
    k_vr = driveline.ring_stiffness_for_shift_complex(k_b, betas, 1.0, etas)
    assert k_vr.shape == (3, 3) and np.all(k_vr > 0)
    series = driveline.series_stiffness(k_b * (1 + 1j), k_vr * (1 + 1j * etas))
    np.testing.assert_allclose(series.real, np.broadcast_to(betas**2 * k_b, (3, 3)), rtol=1e-9)
    with pytest.raises(ValueError, match=r"^frequency_tuning must be one of 'report', "
                                         r"'complex'; got 'exact'$"):
        Design(frequency_tuning="exact")


@pytest.mark.slow
def test_optimal_tuning_is_deterministic():
    d = Design(capacitance=1.6e-6, shunt="resonant", shunt_tuning="optimal")
    first, second = compute_spectra(d), compute_spectra(d.copy())
    assert first.circuit == second.circuit
    assert first.summary == second.summary
    t = first.tuning
    circuit, record = optimal_circuit("resonant", t, 1.6e-6, (10.0, 10_000.0))
    assert record["peak_ft_db"] <= record["rule_peak_ft_db"]
    assert record["peak_ft_db"] == pytest.approx(first.summary.peak_ft_db, abs=1e-9)
    assert record["evaluations"] > 10
