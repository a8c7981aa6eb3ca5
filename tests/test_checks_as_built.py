"""Every check judges the ring as built (the ring-as-built issue): the design's checks, its
tolerance builds and its map cells agree, for every circuit and with compliant links."""

import math
import os

import pytest
from hypothesis import HealthCheck, given, settings

from vibring_core import Design, compute_spectra, design_checks, sample, tolerance
from vibring_core.checks import STATUS_CODES, VERDICT_CODES, verdict

from design_strategies import circuit_designs

C = 1.6e-6  # Table 1's stack capacitance [F]


def _built_ratio(design):
    """Re k~_vr(f_n)/k_b of the built ring, from the equations (eqs 20, 42, 44; links in
    series, model-notes) and the parts Table 10 sized, independently of the checks."""
    d = compute_spectra(design).derived
    f_n = d.f_n_target_hz
    w = 2 * math.pi * f_n
    k_sc = d.stack_k_sc_n_per_m if d.stack_k_sc_n_per_m is not None else d.k_sc_n_per_m
    kappa = d.stack_kappa if d.stack_kappa is not None else design.kappa
    if design.link_stiffness is not None:
        share = design.link_stiffness / (k_sc + design.link_stiffness)
        kappa, k_sc = kappa * math.sqrt(share), k_sc * share
    x = 1j * w * design.capacitance * d.r_l_ohm
    h = 1 + kappa**2 / (1 - kappa**2 + 1 / x)
    g = 1 / math.tan(math.radians(design.link_angle)) ** 2
    return (d.k_cage_n_per_m + k_sc * h * g).real / design.k_b


def test_ring_stiffer_judges_the_ring_as_built():
    """β 0.7075 with 645 N/µm links: the check said 1.00× and passed (the target), while every
    zero-spread build failed it; the built ring is 0.91× the bearing."""
    design = Design(beta=0.7075, link_stiffness=645e6, capacitance=C)
    check = next(c for c in design_checks(design) if c.id == "ring_stiffer_than_bearing")
    assert check.status == "warn"
    assert check.value == pytest.approx(_built_ratio(design), rel=1e-9)
    assert check.value == pytest.approx(0.914, abs=0.001)
    assert "target k_vr,n 1.00×" in check.message
    r = tolerance(design, {"kappa": ("normal", 0.0)}, n=4)
    assert r.yield_checks == 1.0 and r.yield_sound == 0.0  # warned, as the design is


@pytest.mark.parametrize("inputs", [
    {}, {"capacitance": C}, {"capacitance": C, "link_stiffness": 49e6, "kappa": 0.72},
    {"capacitance": C, "beta": 0.7075, "link_stiffness": 645e6},
    {"capacitance": C, "shunt": "resonant"},
    {"capacitance": C, "shunt": "resonant", "link_stiffness": 200e6},
    {"capacitance": C, "shunt": "negative_capacitance"},
    {"capacitance": C, "shunt": "negative_capacitance", "link_stiffness": 200e6},
    {"capacitance": C, "shunt": "resistive", "shunt_tuning": "manual", "resistance": 500.0},
    {"capacitance": C, "kappa": 0.5, "alpha": 0.4, "beta": 0.9},
])
def test_zero_spread_builds_and_map_cells_get_the_designs_own_verdict(inputs):
    design = Design(**inputs)
    own = VERDICT_CODES[verdict(design_checks(design))]
    r = tolerance(design, {"k_b": ("normal", 0.0)}, n=3)
    assert r.metrics["verdict"].tolist() == [own] * 3
    cell = sample(design, kappa=[design.kappa])
    assert int(cell.metrics["verdict"][0]) == own


@pytest.mark.slow
@settings(max_examples=int(os.environ.get("VIBRING_HYPOTHESIS_EXAMPLES", "30")), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(circuit_designs(unstated_capacitance=False, forces=(10.0, 60.0)))
def test_property_zero_spread_and_a_map_cell_judge_the_same_built_ring(design):
    """Done-when: every check, tolerance sample and map cell of a design judges the same
    built ring: zero spread → the design's own verdict, a map cell → every check's status,
    for every circuit, with and without k_bl."""
    checks = design_checks(design)
    own = VERDICT_CODES[verdict(checks)]
    r = tolerance(design, {"kappa": ("normal", 0.0)}, n=2)
    assert r.metrics["verdict"].tolist() == [own] * 2
    cell = sample(design, kappa=[design.kappa]).metrics
    for c in checks:
        assert int(cell[f"status_{c.id}"][0]) == STATUS_CODES[c.status], c.id
