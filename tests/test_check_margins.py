"""Every check says its margin: how far its value lies inside its limit, in the check's unit
(issue 28, "Margins"), in the core, the JSON, the CLI's text, the page's table and the report."""

import json

import pytest
from hypothesis import HealthCheck, given, settings

from vibring_core import Design, design_checks
from vibring_core.checks import Check, limit_margin
from vibring_core.export import checks_json, checks_text

from design_strategies import circuit_designs

C = 1.6e-6  # Table 1's stack capacitance [F]


def _checks(design):
    return {c.id: c for c in design_checks(design)}


@pytest.fixture(scope="module")
def table10_checks():
    """Table 10's design with Table 1's stack capacitance."""
    return _checks(Design(capacitance=C))


def test_limit_margin_by_sense():
    assert limit_margin(3.0, 5.0, "max") == 2.0
    assert limit_margin(3.0, 5.0, "min") == -2.0
    assert limit_margin(-0.03, 0.02, "abs") == pytest.approx(-0.01, abs=1e-15)
    assert limit_margin(None, 5.0, "max") is None and limit_margin(3.0, None, "max") is None
    with pytest.raises(ValueError, match=r"sense must be one of max, min, abs; got 'below'"):
        limit_margin(3.0, 5.0, "below")


def test_a_margin_must_be_finite():
    with pytest.raises(ValueError, match=r"x: margin must be finite; got -inf"):
        Check("x", "pass", float("inf"), 1.0, "-", "", "max")


def test_table10_margins_in_the_checks_units(table10_checks):
    c = table10_checks
    # Limits the value must stay under: limit − value, in the unit.
    for name in ("stack_compression", "resistor_power", "stack_voltage", "radial_load",
                 "depolarising_field"):
        assert c[name].sense == "max"
        assert c[name].margin == pytest.approx(c[name].limit - c[name].value, rel=1e-12)
    # Limits it must reach: value − limit.
    assert c["reduction"].margin == pytest.approx(c["reduction"].value - 3.0, rel=1e-12)
    assert c["force_transfer"].margin == pytest.approx(0.8 - 0.5, rel=1e-12)  # 1 − α
    # Either way: the frequency shift within ±2 %.
    shift = c["frequency_shift"]
    assert shift.margin == pytest.approx(0.02 - abs(shift.value), rel=1e-12)
    # The band: its nearer frequency (the 800 Hz target) from the nearer edge (10 Hz).
    assert c["frequency_band"].margin == pytest.approx(790.0, abs=1e-9)
    # The stack C, k_sc and t disagree (44 % apart): the margin is past the 10 % limit.
    assert c["realisable_stack"].status == "warn"
    assert c["realisable_stack"].margin == pytest.approx(0.1 - c["realisable_stack"].value)
    assert c["realisable_stack"].margin < 0


def test_coupling_margin_is_to_the_limit_that_binds():
    low, high = _checks(Design(kappa=0.2))["coupling_realism"], \
        _checks(Design(kappa=0.9))["coupling_realism"]
    assert (low.status, low.limit, low.sense) == ("warn", 0.3, "min")
    assert low.margin == pytest.approx(-0.1, abs=1e-12)
    assert (high.status, high.sense) == ("warn", "max") and high.margin < 0


def test_an_unbounded_reduction_has_no_number_for_its_margin():
    check = _checks(Design(eta_b=0.0))["reduction"]
    assert check.unbounded and check.value is None and check.margin is None
    row = next(line for line in checks_text([check]).splitlines() if "reduction" in line)
    assert row.split()[2:4] == ["unbounded", "3"] and row.split()[4] == "unbounded"
    data = json.loads(checks_json([check]))["checks"][0]
    assert data["margin"] is None and data["unbounded"] is True


def test_json_carries_each_margin(table10_checks):
    data = {c["id"]: c for c in json.loads(checks_json(list(table10_checks.values())))["checks"]}
    for name, check in table10_checks.items():
        assert data[name]["margin"] == check.margin
        assert data[name]["sense"] == check.sense


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(design=circuit_designs(forces=(10.0, 60.0, 120.0)))
def test_a_passing_check_is_inside_its_limit_and_a_warning_past_it(design):
    """Pass ⇒ margin ≥ 0; warn or fail ⇒ margin < 0, except the negative capacitance, whose
    limit is stability and whose warning is a thin (< 10 %) margin to it."""
    for check in design_checks(design):
        if check.margin is None:
            continue
        if check.status == "pass":
            assert check.margin >= 0, check
        elif check.status in ("warn", "fail") and check.id != "negative_capacitance_stability":
            assert check.margin < 0, check
        elif check.id == "negative_capacitance_stability" and check.status == "warn":
            assert 0 < check.margin < 0.1 * check.limit + 1e-12, check


def test_the_page_and_the_report_show_margins_in_display_units(table10_checks):
    from app.ui.report import report_html
    from app.ui.series import margin_text
    from app.ui.summary import checks_html
    from vibring_core import compute_spectra

    c = table10_checks
    power = (c["resistor_power"].limit - c["resistor_power"].value) * 1e3
    assert margin_text(c["resistor_power"]) == f"margin {power:.3g} mW"
    field = (c["depolarising_field"].limit - c["depolarising_field"].value) / 1e6
    assert margin_text(c["depolarising_field"]) == f"margin {field:.3g} kV/mm"
    assert margin_text(c["realisable_stack"]) == (
        f"past its limit by {abs(c['realisable_stack'].margin) * 100:.3g} %")
    assert margin_text(_checks(Design(eta_b=0.0))["reduction"]) == "margin unbounded"
    page = checks_html(list(c.values()))
    assert page.count('class="vr-margin"') == sum(bool(margin_text(x)) for x in c.values())
    assert f"margin {power:.3g} mW" in page
    design = Design(capacitance=C)
    report = report_html(design, compute_spectra(design), list(c.values()))
    assert f'<span class="margin">[margin {power:.3g} mW]</span>' in report
