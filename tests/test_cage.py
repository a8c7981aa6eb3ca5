"""Compression cage (eqs 32-53) and Figs 25 and 27."""

import numpy as np
import pytest

from vibring_core import cage

PHI = np.radians(np.array([20.0, 30.0, 45.0, 60.0, 80.0]))[:, None]


def _kinematic_g(phi, ratio, a=1e-3, w=2e-3, y_unload=15.8e-3):
    """G = F_ext/(k~ x) from eqs 32-41 with k_cage = 0: G = y' cot(φ_load) / x."""
    x = ratio * a
    _, phi_load, _, y_prime = cage.cage_kinematics(x, a + w, w, y_unload, phi)
    return y_prime / (np.tan(phi_load) * x)


def test_eq43_matches_the_kinematics_of_eqs_32_41():
    ratio = np.geomspace(1e-4, 5e-2, 20)[None, :]
    np.testing.assert_allclose(cage.g_exact(PHI, ratio), _kinematic_g(PHI, ratio), rtol=1e-8)


def test_eq43_tends_to_eq44_and_eq44_is_cot_squared():
    np.testing.assert_allclose(cage.g_linear(PHI), 1 / np.tan(PHI) ** 2, rtol=1e-13)
    np.testing.assert_allclose(cage.g_exact(PHI, 1e-12), cage.g_linear(PHI), rtol=1e-10)


def test_fig25_overestimate_below_one_percent_above_35_degrees(fig25_link_angles):
    angles, ratios = fig25_link_angles
    err = cage.linearization_error(np.radians(angles)[:, None], ratios[None, :])
    assert err.shape == (angles.size, ratios.size)
    assert np.all(err > 0), "eq 44 overestimates"
    assert np.all(err[angles >= 35.0] < 0.01)
    assert np.max(err[angles == 30.0]) > 0.01, "below 35° the overestimate passes 1 %"


def test_linearization_error_is_smaller_with_a_cage():
    phi, ratio = np.radians(30.0), 2e-3
    assert cage.linearization_error(phi, ratio, alpha=0.3) < cage.linearization_error(phi, ratio)
    assert cage.linearization_error(phi, ratio, alpha=0.3) > 0


def test_fig27_eq52_underestimates_stack_force_by_at_most_one_percent():
    phi = np.radians(np.linspace(30.0, 80.0, 11))[:, None]
    ratio = np.linspace(1e-5, 2e-3, 40)[None, :]
    k_cage, k_vr = 0.0, 1e8 * (1 + 0.2j)  # k_cage = 0 as in Fig. 27
    approx = cage.stack_force(400.0, phi, k_cage, k_vr)
    exact = cage.stack_force_exact(400.0, cage.loaded_link_angle(phi, ratio), k_cage, k_vr)
    ratio_52_51 = np.abs(approx / exact)
    assert np.all(ratio_52_51 < 1.0)
    assert np.all(ratio_52_51 >= 0.99)


def test_loaded_angle_matches_eq35():
    a, w = 1e-3, 2e-3
    x = 1.5e-6
    _, phi_load, _, _ = cage.cage_kinematics(x, a + w, w, 15.8e-3, PHI)
    np.testing.assert_allclose(cage.loaded_link_angle(PHI, x / a), phi_load, rtol=1e-12)


def test_eq32_33_unloaded_geometry_closes():
    a, w, y0 = 1e-3, 2e-3, 15.8e-3
    _, _, y_load, y_prime = cage.cage_kinematics(0.0, a + w, w, y0, PHI)
    np.testing.assert_allclose(y_load, y0, rtol=1e-12)
    np.testing.assert_allclose(y_prime, 0.0, atol=1e-15)


def test_eqs_46_to_50_at_the_design_point():
    k, eta, alpha, g = 6.8e7, 0.3, 0.2, cage.g_linear(np.radians(45.0))
    k_vr = cage.ring_stiffness(k, g, alpha)
    k_cage = alpha * k_vr
    complex_ring = cage.ring_complex_stiffness(k_cage, k * (1 + 1j * eta), g)
    assert complex_ring.real == pytest.approx(k_vr, rel=1e-13)  # eq 46-48
    assert complex_ring.imag / complex_ring.real == pytest.approx(
        cage.ring_loss_factor(eta, alpha), rel=1e-13)  # eq 49-50
    assert cage.force_transfer_ratio(0.0, complex_ring) == 1.0  # no cage, no shunt (eq 53)
