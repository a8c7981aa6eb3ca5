"""The declared ranges are the ranges that work: any design inside them (corners included)
gives finite results, checks and exports, never NaN, inf or another exception."""

import re
import math

import numpy as np
import pytest
import param
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from test_properties import SETTINGS
from vibring_core import Design, compute_spectra, design_checks
from vibring_core.checks import STATUSES
from vibring_core.export import checks_json, spectra_csv, spectra_json

GRID = set(Design.grid_parameters())


def within(p: param.Parameter):
    """Values of one input across its whole declared range: log-uniform over wide positive
    ranges, and its bounds themselves."""
    if isinstance(p, param.Selector):
        return st.sampled_from(p.objects)
    lo, hi = p.bounds
    if isinstance(p, param.Integer):
        return st.integers(lo, min(hi, 400))  # the grid size: keep examples quick
    edges = st.sampled_from([lo, hi])
    if lo > 0 and hi / lo > 100:
        inner = st.floats(math.log10(lo), math.log10(hi)).map(
            lambda e: min(max(10.0**e, lo), hi))
    else:
        inner = st.floats(lo, hi)
    values = edges | inner
    return st.none() | values if p.allow_None else values


@st.composite
def declared_designs(draw):
    values = {name: draw(within(p)) for name, p in Design.input_parameters().items()}
    lo, hi = sorted((values["f_min"], values["f_max"]))
    assume(lo < hi)
    values["f_min"], values["f_max"] = lo, hi
    values["radial_load_nominal"], values["radial_load_max"] = sorted(
        (values["radial_load_nominal"], values["radial_load_max"]))
    # Every circuit on the drawn hardware (optimal tuning, ~50 ms a design, has its own tests
    # in test_shunt.py); a circuit other than the report's needs C and, tuned by hand, its
    # values: drawn across their ranges too.
    if values["shunt_tuning"] == "optimal":
        values["shunt_tuning"] = "rule"
    if (values["shunt"], values["shunt_tuning"]) != ("resistive", "rule"):
        for name in ("capacitance", *Design.MANUAL_VALUES[values["shunt"]]):
            if values[name] is None:
                values[name] = draw(within(Design.param[name]).filter(lambda v: v is not None))
    for name in Design.unused_circuit_values(values):  # a value belongs to its circuit
        values[name] = None
    if values["shunt"] == "negative_capacitance" and values["shunt_tuning"] == "manual":
        from vibring_core.design import negative_capacitance_limit_of

        limit = negative_capacitance_limit_of(values)  # past the ring's limit: refused
        assume(values["negative_capacitance"] > limit * values["capacitance"])
    return Design(**values)


def _finite_summary(s):
    for name, value in s.summary.to_dict().items():
        if value is None:  # unbounded: the undamped baseline, or a ring loss factor whose
            # real stiffness reaches zero (said by its frequency)
            assert name in ("baseline_peak_ft_db", "ft_reduction_db") or (
                name == "peak_ring_loss_factor"
                and math.isfinite(s.summary.ring_stiffness_zero_hz)), name
        else:
            assert math.isfinite(value), (name, value)
    for name, value in s.derived.to_dict().items():
        assert math.isfinite(value), (name, value)


@pytest.mark.slow
@settings(SETTINGS)
@given(declared_designs())
def test_every_design_in_the_declared_ranges_evaluates(design):
    if (design.shunt, design.shunt_tuning) != ("resistive", "rule"):
        try:
            s = compute_spectra(design)
        except ValueError as exc:  # a circuit may leave the mode undamped: by hand, or a rule
            # at a vanishing coupling (K → 0 gives the resonant rule R → 0) with η_b = 0
            assert design.shunt_tuning == "manual" or design.eta_b == 0.0
            assert re.match(r"^resistance: the .* circuit .* leaves the driveline mode "
                            r"undamped: peak FT is unbounded", str(exc)), exc
            return
    s = compute_spectra(design)
    _finite_summary(s)
    for name in ("force_transmissibility", "dynamic_compliance", "ring_stiffness",
                 "stack_stiffness", "ring_loss_factor", "power_mean"):
        assert np.all(np.isfinite(getattr(s, name))), name
    checks = design_checks(design, s)
    assert all(c.status in STATUSES for c in checks)
    assert all(c.value is None or math.isfinite(c.value) for c in checks)
    spectra_json(s), spectra_csv(s), checks_json(checks)


CORNERS = [
    dict(kappa=1e-3), dict(kappa=0.999), dict(beta=0.01), dict(beta=0.999),
    dict(link_angle=0.1), dict(link_angle=89.9), dict(f_nb=0.1, f_min=1e-3),
    dict(f_nb=1e6, f_max=1e7), dict(k_b=1.0), dict(k_b=1e13), dict(alpha=0.99),
    dict(f_in=1e-6), dict(f_in=1e6), dict(capacitance=1e-12), dict(capacitance=1.0),
    dict(deflection_ratio=1e-6), dict(eta_b=1.0), dict(kappa=1e-3, eta_b=0.0),
]


@pytest.mark.slow
def test_the_corners_of_every_range_evaluate():
    for corner in CORNERS:
        s = compute_spectra(Design(**corner))
        _finite_summary(s)
        spectra_json(s)


def test_the_corner_a_ci_run_found_evaluates():
    """A resonant shunt at the corner of every range: its power numerator vanished and the
    Newton step once divided 0 by 0 (RuntimeWarning → error)."""
    design = Design(kappa=0.001, capacitance=1e-12, rated_voltage=0.001, shunt="resonant",
                    alpha=0.0, link_angle=89.9, link_stiffness=1000.0, deflection_ratio=1e-06,
                    beta=0.999, f_nb=0.1, k_b=1e6, eta_b=0.0, f_in=1e-06,
                    radial_load_nominal=0.001, radial_load_max=0.001, stack_preload=0.001,
                    layer_thickness=1e-06, coercive_field=1000.0, resistor_power_rating=1e-06,
                    f_min=0.001, f_max=1.0, points=2)
    s = compute_spectra(design)
    _finite_summary(s)
    assert all(c.value is None or math.isfinite(c.value) for c in design_checks(design, s))


def test_a_negative_capacitance_equal_to_the_stacks_makes_its_loss_factor_unbounded():
    """Found by the test above: C_n = C cancels the stack's real stiffness exactly (Re H = 0),
    so its loss factor Im/Re is unbounded: inf in the result, said as null in JSON and an
    empty field in CSV, without a warning (warnings are errors here) and nothing else lost."""
    import json

    design = Design(kappa=0.5, capacitance=1e-12, shunt="negative_capacitance",
                    shunt_tuning="manual", resistance=0.001, negative_capacitance=1e-12)
    s = compute_spectra(design)
    zero = s.stack_stiffness.real == 0.0
    assert zero[0] and zero.sum() > 1000  # (at κ 0.7 the cancellation leaves 1e-8 N/m)
    np.testing.assert_array_equal(np.isinf(s.stack_loss_factor), zero)
    assert np.all(np.isfinite(s.ring_loss_factor)) and np.all(np.isfinite(s.power_mean))
    data = json.loads(spectra_json(s))
    assert [v is None for v in data["stack_loss_factor"]] == zero.tolist()
    assert all(math.isfinite(v) for v in data["ring_loss_factor"])
    header, first = spectra_csv(s).splitlines()[:2]
    names = header.split(",")
    column = names.index(next(h for h in names if h.startswith("stack_loss_factor")))
    assert first.split(",")[column] == ""
    checks_json(design_checks(design, s))
