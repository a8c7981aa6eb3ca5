"""Properties over the valid design space (hypothesis): finite, passive, energy-conserving.

Designs are drawn across the declared ranges, which stop short of the singular ends (see
test_declared_ranges.py for every corner).
"""

import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vibring_core import Design, compute_spectra, design_checks, stack
from vibring_core.checks import STATUSES
from vibring_core.export import spectra_csv, spectra_json


def _open(lo, hi, margin=1e-6):
    return st.floats(lo + margin * (hi - lo), hi - margin * (hi - lo))


designs = st.builds(
    Design,
    kappa=st.floats(1e-3, 0.999),
    alpha=st.floats(0.0, 0.99),
    beta=st.floats(0.01, 0.999),
    link_angle=st.floats(0.1, 89.9),
    f_nb=st.floats(1.0, 1e5),
    k_b=st.floats(1e3, 1e12),
    eta_b=st.floats(0.0, 1.0),
    f_in=st.floats(1e-3, 1e4),
    capacitance=st.none() | st.floats(1e-10, 1e-3),
    points=st.integers(2, 600),
)

#: 60 examples per property by default; VIBRING_HYPOTHESIS_EXAMPLES=2000 for a deeper search.
SETTINGS = settings(max_examples=int(os.environ.get("VIBRING_HYPOTHESIS_EXAMPLES", "60")),
                    deadline=None)

#: Found by hypothesis: a 64-point grid from 10 Hz hits f_n,b = 1000 Hz exactly, and with
#: k_b = 1000 N/m the undamped baseline's denominator is exactly zero there.
EXACT_RESONANCE = dict(kappa=0.5, alpha=0.0, beta=0.5, link_angle=1.0, f_nb=1000.0, k_b=1000.0,
                       eta_b=0.0, f_in=1.0, points=64)


def test_undamped_baseline_exactly_at_resonance_is_unbounded_not_nan():
    import json

    s = compute_spectra(Design(**EXACT_RESONANCE))
    hit = np.flatnonzero(s.frequency_hz == 1000.0)
    assert hit.size == 1
    assert np.isinf(s.baseline_force_transmissibility.real[hit[0]])
    assert s.baseline_force_transmissibility.imag[hit[0]] == 0.0
    assert np.sum(~np.isfinite(s.baseline_force_transmissibility)) == 1
    data = json.loads(spectra_json(s))
    assert data["baseline_force_transmissibility"]["re"][hit[0]] is None
    assert data["summary"]["baseline_peak_ft_db"] is None
    row = spectra_csv(s).splitlines()[1 + hit[0]].split(",")
    assert row[3] == "" and row[0] == "1000"


@pytest.mark.slow
@SETTINGS
@given(designs)
def test_outputs_are_finite_and_serialisable(design):
    s = compute_spectra(design)
    for name in ("force_transmissibility", "dynamic_compliance", "stack_stiffness",
                 "ring_stiffness", "stack_force", "stack_loss_factor", "ring_loss_factor",
                 "power_mean", "power_peak"):
        assert np.all(np.isfinite(getattr(s, name))), name
    # The baseline is unbounded only where it must be: undamped, exactly at resonance.
    for name in ("baseline_force_transmissibility", "baseline_dynamic_compliance"):
        values = getattr(s, name)
        assert not np.any(np.isnan(values)), name
        if design.eta_b > 0:
            assert np.all(np.isfinite(values)), name
    spectra_json(s)  # raises on NaN or on an infinity other than the unbounded baseline
    spectra_csv(s)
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
