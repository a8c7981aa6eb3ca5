"""Design checks: each status branch and the report reference in each message."""

import pytest

from vibring_core.checks import verdict
from vibring_core import Design, compute_spectra, design_checks


def _check(design, check_id):
    return {c.id: c for c in design_checks(design)}[check_id]


def test_default_design_passes_everything_but_voltage():
    checks = design_checks(Design())
    assert [c.id for c in checks] == [
        "reduction", "frequency_shift", "frequency_band", "ring_stiffer_than_bearing",
        "link_angle_linearization", "force_transfer", "loss_factor_tuning", "radial_load",
        "coupling_realism", "stack_voltage"]
    assert [c.status for c in checks[:-1]] == ["pass"] * 9
    assert verdict(checks) == "sound"
    assert checks[-1].status == "info" and checks[-1].value is None
    assert checks[-1].message.startswith("Not evaluated")


def test_checks_reuse_given_spectra():
    d = Design(kappa=0.9)
    s = compute_spectra(d)
    assert [c.to_dict() for c in design_checks(d, s)] == [c.to_dict() for c in design_checks(d)]


def test_frequency_shift_warns_for_heavy_damping():
    c = _check(Design(kappa=0.9), "frequency_shift")
    assert c.status == "warn" and c.value > 0.02 and "Sec. 3.4.4" in c.message


@pytest.mark.parametrize("beta,status", [(0.8, "pass"), (0.7072, "pass"), (0.7, "warn")])
def test_ring_stiffer_than_bearing(beta, status):
    c = _check(Design(beta=beta), "ring_stiffer_than_bearing")
    assert c.status == status and c.value == pytest.approx(beta**2 / (1 - beta**2))
    assert "Lesson 1" in c.message


@pytest.mark.parametrize("angle,status", [(45.0, "pass"), (35.0, "pass"), (30.0, "warn")])
def test_link_angle_linearization_follows_fig25(angle, status):
    c = _check(Design(link_angle=angle), "link_angle_linearization")
    assert c.status == status and "Fig. 25" in c.message


@pytest.mark.parametrize("alpha,status", [(0.2, "pass"), (0.45, "warn")])
def test_force_transfer(alpha, status):
    c = _check(Design(alpha=alpha), "force_transfer")
    assert c.status == status and "eq 53" in c.message


@pytest.mark.parametrize("design,status", [(Design(), "pass"), (Design(alpha=0.0), "pass"),
                                           (Design(alpha=0.5, beta=0.5), "warn")])
def test_loss_factor_tuning(design, status):
    c = _check(design, "loss_factor_tuning")
    assert c.status == status and "eq" in c.message
    if design.alpha == 0.0:
        assert abs(c.value) < 1e-9, "without a cage the ring is the stack: eq 50 is exact"


@pytest.mark.parametrize("f_in,status", [(10.0, "pass"), (60.0, "warn"), (120.0, "fail")])
def test_radial_load_against_table1(f_in, status):
    c = _check(Design(f_in=f_in), "radial_load")
    assert c.status == status and "Table 1" in c.message
    assert c.value == pytest.approx(f_in * 10 ** (compute_spectra(Design(f_in=f_in))
                                                  .summary.peak_ft_db / 20))


@pytest.mark.parametrize("kappa,status", [(0.72, "pass"), (0.9, "warn"), (0.96, "fail")])
def test_coupling_realism(kappa, status):
    assert _check(Design(kappa=kappa), "coupling_realism").status == status


@pytest.mark.parametrize("rated,status", [(200.0, "pass"), (4.0, "warn"), (3.0, "fail")])
def test_stack_voltage(rated, status):
    d = Design(capacitance=1.6e-6, rated_voltage=rated)
    c = _check(d, "stack_voltage")
    peak = compute_spectra(d).summary.peak_stack_voltage_v
    assert 3.2 < peak <= 4.0  # so 4 V is the warn band (80-100 %) and 3 V fails
    assert c.status == status and c.value == pytest.approx(peak) and "Ω" in c.message



# -- the verdict and the checks that judge the reduction and the band (issue: never mislead) --
def test_a_ring_that_raises_peak_ft_fails_and_the_verdict_says_not_sound():
    """κ = 0.03: Peak FT 43.70 dB against a 40.00 dB baseline once passed 6 of 7 checks."""
    design = Design(kappa=0.03)
    spectra = compute_spectra(design)
    checks = {c.id: c for c in design_checks(design, spectra)}
    assert spectra.summary.ft_reduction_db == pytest.approx(-3.70, abs=0.01)
    assert checks["reduction"].status == "fail"
    assert "makes the vibration worse" in checks["reduction"].message
    assert checks["reduction"].value == pytest.approx(spectra.summary.ft_reduction_db)
    assert checks["coupling_realism"].status == "warn" and "low" in (
        checks["coupling_realism"].message)
    assert verdict(list(checks.values())) == "not sound"


def test_a_small_reduction_warns():
    design = Design(kappa=0.1, eta_b=0.5)  # once −3.96 dB with 7 passes: a fail now
    checks = {c.id: c for c in design_checks(design)}
    assert checks["reduction"].status == "fail"
    small = Design(kappa=0.4, eta_b=0.05)  # 1.15 dB
    check = _check(small, "reduction")
    assert 0.0 < check.value < 3.0 and check.status == "warn" and "under 3 dB" in check.message
    assert _check(Design(), "reduction").status == "pass"  # 20.02 dB


def test_an_unbounded_baseline_passes_the_reduction_check():
    checks = {c.id: c for c in design_checks(Design(eta_b=0.0))}
    assert checks["reduction"].status == "pass" and "unbounded" in checks["reduction"].message


def test_a_band_that_misses_the_resonance_warns():
    """f_min = 5000 Hz: the band 5-10 kHz holds neither the target nor f_n,b."""
    checks = {c.id: c for c in design_checks(Design(f_min=5000.0))}
    band = checks["frequency_band"]
    assert band.status == "warn" and "outside the band 5000-10000 Hz" in band.message
    assert verdict(list(checks.values())) == "sound with warnings"


def test_verdict_ignores_info_and_ranks_fail_over_warn():
    from vibring_core.checks import Check

    info = Check("x", "info", None, None, "-", "")
    warn = Check("y", "warn", None, None, "-", "")
    fail = Check("z", "fail", None, None, "-", "")
    assert verdict([info]) == "sound"
    assert verdict([info, warn]) == "sound with warnings"
    assert verdict([warn, fail]) == "not sound"
