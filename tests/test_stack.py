"""Shunted stack model (eqs 10-31, Table 3)."""

import numpy as np
import pytest

from vibring_core import stack

F = np.geomspace(1.0, 1e5, 301)
C = 2e-6
K_SC = 5e7


def test_eq20_short_and_open_circuit_limits():
    kappa = 0.7
    assert stack.stiffness_factor(kappa, F, C, 0.0) == pytest.approx(1.0, abs=0)
    k_oc = stack.complex_stiffness(K_SC, kappa, F, C, np.inf)
    np.testing.assert_allclose(k_oc, K_SC / (1 - kappa**2), rtol=1e-14)
    # Approaching the limits continuously.
    np.testing.assert_allclose(stack.stiffness_factor(kappa, F, C, 1e-9), 1.0, rtol=1e-6)
    np.testing.assert_allclose(stack.stiffness_factor(kappa, F, C, 1e12), 1 / (1 - 0.49),
                               rtol=1e-6)


def test_eq17_and_eq18_19_agree():
    kappa = 0.72
    d_eff = np.sqrt(kappa**2 * C / K_SC)  # eq 19 solved for d_eff
    k_oc = stack.open_circuit_stiffness(K_SC, d_eff, C)
    assert k_oc == pytest.approx(K_SC / (1 - kappa**2), rel=1e-13)
    assert stack.coupling_from_stiffness(K_SC, k_oc) == pytest.approx(kappa, rel=1e-13)
    assert stack.coupling_from_piezo(d_eff, K_SC, C) == pytest.approx(kappa, rel=1e-13)


@pytest.mark.parametrize("z", [100.0, 1e3 + 500j, 2e3 - 800j, 50j])
def test_eq16_equals_eq20(z):
    kappa = 0.6
    d_eff = np.sqrt(kappa**2 * C / K_SC)
    np.testing.assert_allclose(stack.complex_stiffness_from_piezo(K_SC, d_eff, C, F, z),
                               stack.complex_stiffness(K_SC, kappa, F, C, z), rtol=1e-12)


def test_eq29_is_the_loss_factor_of_eq20():
    kappa, r = 0.7, 300.0
    h = stack.stiffness_factor(kappa, F, C, r)
    np.testing.assert_allclose(stack.loss_factor(kappa, F, C, r), h.imag / h.real, rtol=1e-12)
    np.testing.assert_allclose(stack.resistive_stiffness_factor(kappa, F, r * C), h, rtol=1e-13)


@pytest.mark.parametrize("kappa", [0.3, 0.7, 0.9])
def test_eq30_maximises_eq29_to_eq31(kappa):
    f = 800.0
    r_max = stack.optimal_resistance(kappa, f, C)
    eta = stack.loss_factor(kappa, f, C, r_max * np.array([0.9, 0.99, 1.0, 1.01, 1.1]))
    assert np.argmax(eta) == 2
    assert eta[2] == pytest.approx(stack.max_loss_factor(kappa), rel=1e-13)


def test_eta_never_exceeds_eta_max():
    kappa = np.array([0.2, 0.5, 0.7, 0.95])[:, None, None]
    r = np.geomspace(1.0, 1e6, 40)[None, :, None]
    eta = stack.loss_factor(kappa, F[None, None, :], C, r)
    assert eta.shape == (4, 40, F.size)
    assert np.all(eta <= stack.max_loss_factor(kappa) * (1 + 1e-12))
    assert np.all(eta >= 0)


def test_eq14_eq15_power_and_energy_balance():
    kappa, r = 0.7, 250.0
    d_eff = np.sqrt(kappa**2 * C / K_SC)
    k = stack.complex_stiffness(K_SC, kappa, F, C, r)
    f_stack = 10.0 * np.exp(0.3j)  # compressive force phasor F'
    v = stack.stack_voltage(-f_stack, d_eff, C, F, r)
    p_complex, p_mean = stack.load_power(v, r)
    np.testing.assert_allclose(np.abs(p_complex), 2 * p_mean, rtol=1e-12)
    np.testing.assert_allclose(stack.resistive_power(f_stack, kappa, K_SC, F, r * C),
                               np.abs(p_complex), rtol=1e-12)
    mechanical = 0.5 * 2 * np.pi * F * k.imag * np.abs(f_stack / k) ** 2
    np.testing.assert_allclose(p_mean, mechanical, rtol=1e-10)


def test_eq10_element_properties(nce51_element):
    k_sc, cap, d_eff = stack.element_to_stack(**nce51_element)
    e = nce51_element
    assert k_sc == pytest.approx(e["area"] / (e["n_elements"] * e["thickness"] * e["compliance"]))
    assert cap == pytest.approx(e["n_elements"] * e["area"] * e["permittivity"] / e["thickness"])
    assert d_eff == pytest.approx(e["n_elements"] * e["piezo_constant"])
    # Eq 19 on eq 10 reduces to the element coupling d²/(s^E ε^T).
    expected = np.sqrt(e["piezo_constant"] ** 2 / (e["compliance"] * e["permittivity"]))
    assert stack.coupling_from_piezo(d_eff, k_sc, cap) == pytest.approx(expected, rel=1e-12)


def test_table3_from_element_properties(nce51_element):
    k_sc, cap, d_eff = stack.element_to_stack(**nce51_element)
    p = stack.stack_parameters(k_sc=k_sc, capacitance=cap, d_eff=d_eff)
    assert p.k_oc == pytest.approx(stack.open_circuit_stiffness(k_sc, d_eff, cap), rel=1e-12)
    assert p.kappa == pytest.approx(stack.coupling_from_piezo(d_eff, k_sc, cap), rel=1e-12)


@pytest.mark.parametrize("given", [
    ("kappa", "k_sc", "capacitance"), ("k_sc", "k_oc", "capacitance"), ("kappa", "k_oc", "d_eff"),
    ("d_eff", "capacitance", "kappa"), ("k_sc", "k_oc", "d_eff"), ("kappa", "k_sc", "d_eff"),
])
def test_table3_any_sufficient_three_reproduce_the_set(given):
    truth = stack.stack_parameters(kappa=0.72, k_sc=68e6, capacitance=1.6e-6)
    p = stack.stack_parameters(**{k: getattr(truth, k) for k in given})
    for name in ("kappa", "d_eff", "capacitance", "k_sc", "k_oc"):
        assert getattr(p, name) == pytest.approx(getattr(truth, name), rel=1e-9)


def test_table3_measurements_all_five_consistent():
    truth = stack.stack_parameters(kappa=0.72, k_sc=68e6, capacitance=1.6e-6)
    p = stack.stack_parameters(**{k: v for k, v in vars(truth).items() if k != "warnings"})
    assert p == truth


def test_table3_inconsistent_data_sheet_is_rejected(nce51_element):
    """NCE51's data-sheet k33 = 0.72 disagrees with its d, s and ε through eq 19."""
    k_sc, cap, d_eff = stack.element_to_stack(**nce51_element)
    with pytest.raises(ValueError, match=r"inconsistent: kappa \(eq 19\)"):
        stack.stack_parameters(kappa=0.72, k_sc=k_sc, capacitance=cap, d_eff=d_eff)


def test_table3_validation_branches():
    with pytest.raises(ValueError, match=r"at least three .* got 2 \(kappa, k_sc\)"):
        stack.stack_parameters(kappa=0.5, k_sc=1e7)
    with pytest.raises(ValueError, match=r"kappa must be in \(0, 1\); got 1\.2"):
        stack.stack_parameters(kappa=1.2, k_sc=1e7, capacitance=1e-6)
    with pytest.raises(ValueError, match=r"k_sc must be in \(0, inf\); got -1"):
        stack.stack_parameters(kappa=0.5, k_sc=-1.0, capacitance=1e-6)
    with pytest.raises(ValueError, match=r"capacitance must be a number in \(0, inf\); got 'x'"):
        stack.stack_parameters(kappa=0.5, k_sc=1.0, capacitance="x")
    with pytest.raises(ValueError, match=r"k_oc must be greater than k_sc"):
        stack.stack_parameters(k_sc=2e7, k_oc=1e7, capacitance=1e-6)
    with pytest.raises(ValueError, match=r"cannot determine d_eff, capacitance"):
        stack.stack_parameters(kappa=0.5, k_sc=1e7, k_oc=1e7 / 0.75)
    with pytest.raises(ValueError, match=r"d_eff² k_sc / C must be in \(0, 1\)"):
        stack.stack_parameters(d_eff=1e-6, k_sc=1e7, capacitance=1e-6)


def test_table3_a_real_data_sheet_is_accepted_with_kappa_and_a_warning(nce51_element):
    """κ given with C and k_sc decides; the data sheet's d33 is set aside with both numbers."""
    k_sc, cap, d_eff = stack.element_to_stack(**nce51_element)
    p = stack.stack_parameters(kappa=0.72, k_sc=k_sc, capacitance=cap, d_eff=d_eff,
                               prefer_kappa=True)
    assert p.kappa == 0.72 and p.capacitance == cap and p.k_sc == k_sc
    assert p.d_eff == pytest.approx(stack.piezo_constant(0.72, cap, k_sc), rel=1e-12)
    via = stack.coupling_from_piezo(d_eff, k_sc, cap)
    assert via == pytest.approx(0.82, abs=0.01)
    (warning,) = p.warnings
    assert f"κ = {via:.3f} (eq 19) against the given κ = 0.720" in warning
    # A consistent set gives no warning; a disagreeing k_oc gets one too.
    assert stack.stack_parameters(kappa=0.72, k_sc=k_sc, capacitance=cap, prefer_kappa=True,
                                  d_eff=p.d_eff).warnings == ()
    bad = stack.stack_parameters(kappa=0.72, k_sc=k_sc, capacitance=cap, prefer_kappa=True,
                                 k_oc=1.5 * k_sc)
    assert "eq 18" in bad.warnings[0] and bad.k_oc == pytest.approx(k_sc / (1 - 0.72**2))


def test_stack_capacitance_from_a_stated_layer_thickness(nce51_element):
    """The Table 1 stack (15.8 mm of 0.1 mm NCE51 layers, 5 × 5 mm): C = n ε A / t, the same
    as eq 10's element route; k_sc·C = A² ε/(t² s) ties the geometry (t the layer, not the
    stack height the model-notes write)."""
    e = nce51_element
    c = stack.stack_capacitance(15.8e-3, 1e-4, 25e-6, 1850)
    k_sc, cap, _ = stack.element_to_stack(**e)
    assert c == pytest.approx(cap, rel=1e-12)
    assert k_sc * c == pytest.approx(e["area"] ** 2 * e["permittivity"]
                                     / (1e-4**2 * e["compliance"]), rel=1e-12)
