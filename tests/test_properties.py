"""Properties over the valid design space (hypothesis): finite, passive, energy-conserving.

The open ends of singular ranges are sampled down to 1e-6 of their bound: closer still, doubles
over- or underflow (e.g. cot² of a link angle below 1e-150°), which is numerics, not physics.
"""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from vibring_core import Design, compute_spectra, design_checks, stack
from vibring_core.checks import STATUSES
from vibring_core.export import spectra_json


def _open(lo, hi, margin=1e-6):
    return st.floats(lo + margin * (hi - lo), hi - margin * (hi - lo))


designs = st.builds(
    Design,
    kappa=_open(0.0, 1.0),
    alpha=st.floats(0.0, 1.0 - 1e-6),
    beta=_open(0.0, 1.0),
    link_angle=_open(0.0, 90.0),
    f_nb=st.floats(1.0, 1e5),
    k_b=st.floats(1e3, 1e12),
    eta_b=st.floats(0.0, 1.0),
    f_in=st.floats(1e-3, 1e4),
    capacitance=st.none() | st.floats(1e-10, 1e-3),
    points=st.integers(2, 600),
)

SETTINGS = settings(max_examples=60, deadline=None)


@SETTINGS
@given(designs)
def test_outputs_are_finite_and_serialisable(design):
    s = compute_spectra(design)
    for name in ("force_transmissibility", "dynamic_compliance", "stack_stiffness",
                 "ring_stiffness", "stack_force", "stack_loss_factor", "ring_loss_factor",
                 "power_mean", "power_peak"):
        assert np.all(np.isfinite(getattr(s, name))), name
    spectra_json(s)  # raises on NaN or infinity
    assert all(c.status in STATUSES for c in design_checks(design, s))


@SETTINGS
@given(designs)
def test_passivity_and_loss_factor_bound(design):
    s = compute_spectra(design)
    assert np.all(s.stack_stiffness.imag >= 0)
    assert np.all(s.ring_stiffness.imag >= 0)
    assert np.all(s.power_mean >= 0)
    eta_max = stack.max_loss_factor(design.kappa)
    assert np.all(s.stack_loss_factor <= eta_max * (1 + 1e-9))
    assert s.summary.peak_ring_loss_factor <= eta_max * (1 + 1e-9)


@SETTINGS
@given(designs)
def test_energy_balance(design):
    s = compute_spectra(design)
    omega = 2 * np.pi * s.frequency_hz
    mech = 0.5 * omega * s.stack_stiffness.imag * np.abs(s.stack_force / s.stack_stiffness) ** 2
    np.testing.assert_allclose(s.power_mean, mech, rtol=1e-7, atol=1e-300)


@SETTINGS
@given(designs)
def test_ft_tends_to_one_at_low_frequency(design):
    f_low = design.beta * design.f_nb * 1e-5
    s = compute_spectra(design, frequency_hz=[f_low])
    np.testing.assert_allclose(np.abs(s.force_transmissibility), 1.0, rtol=1e-6)


@SETTINGS
@given(kappa=_open(0.0, 1.0), resistance=st.floats(0.0, 1e9),
       reactance=st.floats(-1e9, 1e9), f=st.floats(1e-2, 1e6), cap=st.floats(1e-12, 1e-2))
def test_any_passive_shunt_is_passive(kappa, resistance, reactance, f, cap):
    """Eq 20 for any z_L with Re z_L >= 0 gives Im k~ >= 0 and k_sc <= |k~| bounds."""
    h = stack.stiffness_factor(kappa, f, cap, complex(resistance, reactance))
    assert h.imag >= -1e-12
    if resistance > 0:
        assert stack.loss_factor(kappa, f, cap, resistance) <= stack.max_loss_factor(kappa) * (
            1 + 1e-9)
