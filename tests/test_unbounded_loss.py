"""An unbounded quantity is never a number: where the resonant shunt drives the ring's real
stiffness through zero (κ 0.9, case 1: min −0.19 k_b) the ring loss factor is unbounded."""

import math

import numpy as np
import pytest

from app.ui.series import ring_loss_factor, ring_loss_text, stack_loss_factor
from vibring_core import Design, compute_spectra, sample, tolerance
from vibring_core.export import spectra_json

#: Table 10 case 1 at κ 0.9 with the resonant shunt by its rule (the issue's example).
CASE1_RESONANT_K09 = dict(kappa=0.9, alpha=0.2, beta=0.8, eta_b=0.0, capacitance=1.6e-6,
                          shunt="resonant")


def _real_stiffness(design, f):
    """Re k~_vr from eqs 20, 42, 44 written out, with the circuit the design chose."""
    s = compute_spectra(design)
    c, d = design.capacitance, s.derived
    z = s.circuit.resistance + 2j * math.pi * f * s.circuit.inductance
    x = 2j * math.pi * f * c * z
    kappa = design.kappa
    h = (1 + x) / (1 + (1 - kappa**2) * x)
    return (d.k_cage_n_per_m + d.k_sc_n_per_m * h * d.g).real


def test_the_zero_crossing_is_said_and_the_loss_factor_is_not_a_number():
    design = Design(**CASE1_RESONANT_K09)
    s = compute_spectra(design)
    f = np.geomspace(10, 1e4, 400_001)
    re = _real_stiffness(design, f)
    assert re.min() / design.k_b == pytest.approx(-0.19, abs=0.01)
    first = f[np.flatnonzero(re <= 0)[0]]
    assert s.summary.peak_ring_loss_factor is None
    assert s.summary.ring_stiffness_zero_hz == pytest.approx(first, rel=1e-4)
    assert "unbounded (Re k_vr crosses zero at" in ring_loss_text(s.summary)
    assert '"peak_ring_loss_factor": null' in spectra_json(s)
    shown = ring_loss_factor(s)
    assert np.nanmax(shown) <= 10.0 and np.isnan(shown).any()
    stack = stack_loss_factor(s)  # the stack's own Re H crosses zero as well
    assert np.abs(s.stack_loss_factor).max() > 1e3
    assert np.nanmax(np.abs(stack)) <= 10.0 and np.isnan(stack).any()


def test_a_bounded_ring_keeps_its_number():
    s = compute_spectra(Design(**{**CASE1_RESONANT_K09, "kappa": 0.7}))
    assert s.summary.ring_stiffness_zero_hz is None
    assert 0.0 < s.summary.peak_ring_loss_factor < 10.0
    assert np.array_equal(ring_loss_factor(s), s.ring_loss_factor)


def test_the_batched_path_says_the_same():
    kappas = np.linspace(0.6, 0.95, 15)
    m = sample(Design(**CASE1_RESONANT_K09), kappa=kappas).metrics
    for i, kappa in enumerate(kappas):
        one = compute_spectra(Design(**{**CASE1_RESONANT_K09, "kappa": float(kappa)})).summary
        if one.peak_ring_loss_factor is None:
            assert np.isnan(m["peak_ring_loss_factor"][i])
            assert m["ring_stiffness_zero_hz"][i] == pytest.approx(one.ring_stiffness_zero_hz,
                                                                    rel=1e-9)
        else:
            assert np.isnan(m["ring_stiffness_zero_hz"][i])
            assert m["peak_ring_loss_factor"][i] == pytest.approx(one.peak_ring_loss_factor,
                                                                   rel=1e-6)
    assert np.isnan(m["peak_ring_loss_factor"]).any() and np.isfinite(
        m["peak_ring_loss_factor"]).any()


def test_tolerance_leaves_unbounded_builds_out_of_the_loss_band():
    r = tolerance(Design(**CASE1_RESONANT_K09), {"kappa": ("normal", 0.001)}, n=20)
    assert np.isnan(r.metrics["peak_ring_loss_factor"]).all()
