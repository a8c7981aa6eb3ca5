"""The series negative capacitance's stability limit is c = C_n/C > C₀/C, derived from the
closed-loop poles (the ring-as-built issue): c = 0.95 is stable and no longer refused, and the
warning says a *rise* of C makes it unstable."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vibring_core import Design, compute_spectra, design_checks, tolerance
from vibring_core.shunt import negative_capacitance_limit, negative_capacitance_poles

C = 1.6e-6


def _ring(design):
    t = compute_spectra(design).tuning
    return t, float(negative_capacitance_limit(t.kappa, t.k_sc, t.k_cage, t.g))


def _largest_real_pole(design, t, c, resistance=50.0):
    return float(np.max(negative_capacitance_poles(
        float(t.kappa), float(t.k_sc), float(t.k_cage), float(t.g), design.k_b, float(t.m_s),
        C, resistance, c * C).real))


@pytest.mark.parametrize("kappa,expected", [(0.5, 0.944), (0.7, 0.878), (0.9, 0.760)])
def test_case1_limits_are_where_a_pole_crosses(kappa, expected):
    """Case 1 (α 0.2, β 0.8, φ 45°): the limit is the model-notes' value, and a closed-loop
    pole crosses into the right half-plane exactly there (just below: unstable; just above:
    stable)."""
    design = Design(kappa=kappa, alpha=0.2, eta_b=0.0, capacitance=C)
    t, limit = _ring(design)
    assert limit == pytest.approx(expected, abs=5e-4)
    assert _largest_real_pole(design, t, limit * (1 - 1e-3)) > 0.0
    assert _largest_real_pole(design, t, limit * (1 + 1e-3)) < 0.0


@settings(max_examples=30, deadline=None)
@given(kappa=st.floats(0.2, 0.95), alpha=st.floats(0.0, 0.6), beta=st.floats(0.5, 0.95),
       links=st.one_of(st.none(), st.floats(2e7, 2e9)), resistance=st.floats(1.0, 1e4))
def test_the_limit_is_the_poles_crossing_for_any_ring(kappa, alpha, beta, links, resistance):
    design = Design(kappa=kappa, alpha=alpha, beta=beta, link_stiffness=links, capacitance=C)
    t, limit = _ring(design)
    assert 0.0 < limit <= 1.0  # 1 with no cage (α 0): the bare stack
    assert _largest_real_pole(design, t, limit * (1 - 1e-4), resistance) > 0.0
    assert _largest_real_pole(design, t, limit * (1 + 1e-4), resistance) < 0.0


def test_c_095_is_stable_and_the_warning_names_a_rise_of_c():
    design = Design(capacitance=C, shunt="negative_capacitance", shunt_tuning="manual",
                    resistance=50.0, negative_capacitance=0.95 * C)
    s = compute_spectra(design)
    assert math.isfinite(s.summary.peak_ft_db)
    check = next(c for c in design_checks(design, s) if c.id == "negative_capacitance_stability")
    assert check.status == "warn" and check.limit == pytest.approx(0.8781, abs=1e-4)
    assert "C rising by 8.2%" in check.message and "drop of C" not in check.message


def test_below_the_limit_is_refused_naming_it():
    with pytest.raises(ValueError, match=r"^negative_capacitance must be greater than C₀ = "
                                         r"0\.8781·C = 1\.405e-06 F, in \(1\.405e-06, 1\] F: "
                                         r"c = C_n/C = 0\.85 is past the stability limit"):
        Design(capacitance=C, shunt="negative_capacitance", shunt_tuning="manual",
               resistance=50.0, negative_capacitance=0.85 * C).validate()


def test_builds_whose_capacitance_rises_past_the_limit_fail():
    """C spread 5 % around a c = 0.95 circuit: a build fails exactly when its C has risen past
    C_n/(C₀/C) (an independent count from the samples)."""
    design = Design(capacitance=C, shunt="negative_capacitance", shunt_tuning="manual",
                    resistance=50.0, negative_capacitance=0.95 * C)
    _, limit = _ring(design)
    r = tolerance(design, {"capacitance": ("normal", 0.05)}, n=400, seed=1)
    unstable = r.samples["capacitance"] * limit >= 0.95 * C
    assert 0 < unstable.sum() < 400
    failed = r.metrics["verdict"] == 2
    np.testing.assert_array_equal(failed[unstable], True)
    assert r.yield_checks == pytest.approx(1 - unstable.mean(), abs=0.1)
