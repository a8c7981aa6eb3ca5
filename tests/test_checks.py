"""Design checks: each status branch and the report reference in each message."""

import pytest

from vibring_core.checks import verdict
from vibring_core import Design, compute_spectra, design_checks
from vibring_core.units import SI


def _check(design, check_id):
    return {c.id: c for c in design_checks(design)}[check_id]


def test_default_design_passes_everything_but_voltage():
    checks = design_checks(Design())
    assert [c.id for c in checks] == [
        "reduction", "frequency_shift", "frequency_band", "ring_stiffer_than_bearing",
        "link_angle_linearization", "force_transfer", "loss_factor_tuning", "radial_load",
        "coupling_realism", "stack_voltage", "stack_compression", "depolarising_field",
        "resistor_power", "realisable_stack"]
    info = {"stack_voltage", "depolarising_field", "realisable_stack"}  # they need C
    assert all(c.status == "pass" for c in checks if c.id not in info)
    assert verdict(checks) == "sound"
    for c in checks:
        if c.id in info:
            assert c.status == "info" and c.value is None
            assert c.message.startswith("Not evaluated")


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


@pytest.mark.parametrize("alpha,status", [(0.2, "pass"), (0.5, "pass"), (0.55, "warn")])
def test_force_transfer_judges_the_static_ratio(alpha, status):
    c = _check(Design(alpha=alpha), "force_transfer")
    assert c.status == status and c.value == pytest.approx(1 - alpha)
    assert "Tables 6-7" in c.message and "eq 53" in c.message


def _off_tune(factor):
    r = compute_spectra(Design(capacitance=1.6e-6)).derived.r_l_ohm
    return Design(capacitance=1.6e-6, shunt_tuning="manual", resistance=factor * r)


@pytest.mark.parametrize("design,status", [(Design(), "pass"), (Design(alpha=0.0), "pass"),
                                           (_off_tune(1.0), "pass"), (_off_tune(10.0), "warn"),
                                           (_off_tune(0.1), "warn")])
def test_loss_factor_tuning_judges_the_damping_at_the_ft_peak(design, status):
    """The ring's loss factor where the FT peak is, against its own maximum: a resistor ten
    times off R_L^max moves the damping a decade away from the resonance."""
    from vibring_core.study import ring_loss_factor_at

    c = _check(design, "loss_factor_tuning")
    s = compute_spectra(design)
    at_peak = ring_loss_factor_at(s, s.summary.peak_ft_frequency_hz)
    assert c.status == status and "eqs 29, 50" in c.message
    assert c.value == pytest.approx(at_peak / s.summary.peak_ring_loss_factor, rel=1e-12)
    assert 0.0 < c.value <= 1.0 + 1e-9


def test_ring_stiffer_than_bearing_says_it_is_beta_above_one_over_root_two():
    assert "exactly β ≥ 1/√2 = 0.707" in _check(Design(), "ring_stiffer_than_bearing").message


@pytest.mark.parametrize("nominal,most,status", [(400.0, 845.0, "pass"), (50.0, 845.0, "warn"),
                                                 (50.0, 60.0, "fail")])
def test_radial_load_limits_are_inputs(nominal, most, status):
    c = _check(Design(radial_load_nominal=nominal, radial_load_max=most), "radial_load")
    assert c.status == status and c.limit == nominal
    assert f"{most if status == 'fail' else nominal:g} N" in c.message
    with pytest.raises(ValueError, match=r"^radial_load_max must be at least "
                                         r"radial_load_nominal=400 N; got 300$"):
        Design(radial_load_max=300.0).validate()


@pytest.mark.parametrize("static,status", [(0.0, "pass"), (350.0, "warn"), (401.0, "fail"),
                                           (700.0, "fail")])
def test_radial_load_is_the_static_load_plus_the_dynamic_peak(static, status):
    """The bearing carries both: the static part against the nominal rating, the sum against
    the maximum; the batched path says the same."""
    from vibring_core import sample

    d = Design(radial_load_static=static)
    dynamic = compute_spectra(d).summary.peak_radial_force_n
    c = _check(d, "radial_load")
    assert c.value == pytest.approx(static + dynamic, rel=1e-12)
    assert c.status == status
    if static:
        assert f"{static:g} N static + {dynamic:.1f} N dynamic" in c.message
    code = sample(d, kappa=[0.7]).metrics["status_radial_load"][0]
    assert code == {"pass": 0, "warn": 1, "fail": 2}[status]


@pytest.mark.parametrize("preload,status", [(375.0, "pass"), (95.0, "warn"), (50.0, "fail")])
def test_stack_compression_against_the_preload(preload, status):
    from vibring_core.study import peak_stack_force

    d = Design(stack_preload=preload)
    c = _check(d, "stack_compression")
    s = compute_spectra(d.copy(points=100_000))
    assert c.value == pytest.approx(peak_stack_force(s)[1], rel=1e-12)
    assert c.value >= abs(s.stack_force).max() * (1 - 1e-9)  # exact, not the grid's
    assert c.status == status and "eq 53" in c.message


@pytest.mark.parametrize("coercive,status", [(1e6, "pass"), (1e5, "warn"), (3e4, "fail")])
def test_depolarising_field_against_the_coercive_field(coercive, status):
    d = Design(capacitance=1.6e-6, coercive_field=coercive)
    c = _check(d, "depolarising_field")
    v = compute_spectra(d).summary.peak_stack_voltage_v
    assert c.value == pytest.approx(v / 1e-4) and c.limit == pytest.approx(coercive / 3)
    assert c.status == status


@pytest.mark.parametrize("rating,status", [(0.25, "pass"), (0.04, "warn"), (0.02, "fail")])
def test_resistor_power_against_its_rating(rating, status):
    c = _check(Design(resistor_power_rating=rating), "resistor_power")
    assert c.value == pytest.approx(compute_spectra(Design()).summary.peak_power_mean_w)
    assert c.status == status and "eq 15" in c.message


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


def test_realisable_stack_states_the_notes_numbers_for_table10_with_c():
    """model-notes: Table 10's 107 N/µm × 1.6 µF needs ≈ 172 where NCE51 at 0.1 mm layers
    gives 53.9; C = 1.6 µF on the 15.8 mm Table 1 stack implies t ≈ 64 µm."""
    c = _check(Design(capacitance=1.6e-6), "realisable_stack")
    assert c.status == "warn"
    for text in ("needs 0.0636 mm layers", "k_sc·C = 172 N·F/m", "(A²ε33T/(t²s33E) = 53.9",
                 "change C or k_sc", "C = 1.6 µF", "on A = 25 mm²"):
        assert text in c.message, text
    si = c.message_in(SI)  # the same sentence, its quantities in SI
    for text in ("needs 6.36e-05 m layers", "C = 1.6e-06 F", "on A = 2.5e-05 m²"):
        assert text in si, text


def test_a_stack_built_from_nce51_layers_is_realisable_and_a_wrong_t_is_said():
    """Independent: a stack of n = h/t NCE51 layers (eq 10, Table 3 row 1) has the C and k_sc
    the check asks for; as a ring given by its parts it passes, and warns with t 20 % off."""
    from vibring_core import Ring, Driveline, ring_spectra
    from vibring_core.checks import STACK_COMPLIANCE, STACK_PERMITTIVITY, spectra_checks
    from vibring_core.stack import element_to_stack

    area, t = 25e-6, 64e-6
    n = 250
    k_sc, cap, _ = element_to_stack(n, area, t, STACK_COMPLIANCE, STACK_PERMITTIVITY, 0.0)
    ring = Ring(kappa=0.72, k_sc=float(k_sc), k_cage=1e7, capacitance=float(cap),
                resistance=150.0)
    for thickness, status in ((t, "pass"), (1.2 * t, "warn")):
        s = ring_spectra(ring, Driveline(), settings=dict(
            layer_thickness=thickness, stack_area=area, stack_height=n * t))
        check = {c.id: c for c in spectra_checks(s)}["realisable_stack"]
        assert check.status == status, check.message
    assert check.value == pytest.approx(1 / 1.2 - 1, abs=1e-9) or check.value == \
        pytest.approx(abs(1 / 1.2 - 1), rel=1e-9)
    assert "change t to about 0.064 mm" in check.message
    assert "change t to about 6.4e-05 m" in check.message_in(SI)
