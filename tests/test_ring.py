"""The ring as built (vibring_core.ring): a Ring given by its parts, a Driveline, Design.build()
and the one response function ring_spectra that compute_spectra stands on."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from vibring_core import Design, Driveline, Ring, compute_spectra, ring_spectra
from vibring_core.checks import design_checks, spectra_checks

from design_strategies import circuit_designs

ROOT = Path(__file__).resolve().parent.parent
TABLE1_RING = ROOT / "docs" / "examples" / "table1-ring.json"

@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(circuit_designs())
def test_build_then_the_response_function_is_the_design_study(design):
    """Done-when: Design.build() → response equals compute_spectra(design) to 1e-12 on random
    designs, every circuit, with and without k_bl (here: exactly, one code path)."""
    s = compute_spectra(design)
    ring, line = design.build()
    r = ring_spectra(ring, line, reference_hz=s.derived.f_n_target_hz,
                     settings={n: getattr(design, n) for n in ("f_min", "f_max", "points")})
    np.testing.assert_allclose(r.force_transmissibility, s.force_transmissibility, rtol=1e-12)
    np.testing.assert_allclose(r.ring_stiffness, s.ring_stiffness, rtol=1e-12)
    np.testing.assert_allclose(r.power_mean, s.power_mean, rtol=1e-12, atol=1e-300)
    for name, value in s.summary.to_dict().items():
        if value is None:  # (a quantity this design does not have, or an unbounded one)
            assert r.summary.to_dict()[name] is None, name
        else:
            assert r.summary.to_dict()[name] == pytest.approx(value, rel=1e-12), name
    # ...and through the ring's own JSON, as a ring file carries it.
    again = Ring.from_dict(json.loads(json.dumps(ring.to_dict())))
    assert again == ring
    assert Driveline.from_dict(json.loads(json.dumps(line.to_dict()))) == line


def test_the_built_ring_holds_only_the_parts_its_circuit_has():
    ring, _ = Design(capacitance=1.6e-6, shunt="resonant").build()
    assert ring.inductance is not None and ring.negative_capacitance is None
    assert "negative_capacitance" not in ring.to_dict()
    ring, _ = Design().build()  # the report's design: R_L^max = RC/C with C unstated
    assert ring.resistance is None and ring.time_constant == pytest.approx(
        compute_spectra(Design()).derived.rc_s, rel=1e-15)


def test_with_compliant_links_the_ring_holds_the_stack_s_own_kappa_and_k_sc():
    design = Design(capacitance=1.6e-6, kappa=0.72, link_stiffness=49e6)
    d = compute_spectra(design).derived
    ring, _ = design.build()
    assert ring.kappa == 0.72
    assert ring.k_sc == pytest.approx(d.stack_k_sc_n_per_m, rel=1e-15)
    # The stack as the ring sees it, by the series spring written out (model-notes):
    share = 49e6 / (ring.k_sc + 49e6)
    assert ring.stack_as_seen() == pytest.approx((0.72 * math.sqrt(share), ring.k_sc * share),
                                                 rel=1e-14)


def test_the_implied_design_numbers_of_a_built_ring_are_the_design_s():
    """Rigid links, report circuit: α and β the ring implies are the design's targets."""
    design = Design(kappa=0.6, alpha=0.3, beta=0.85)
    s = ring_spectra(*design.build())  # reference: the ring's own natural frequency
    assert s.inputs["alpha"] == pytest.approx(0.3, abs=2e-3)  # Re H at f vs at f_n
    assert s.inputs["beta"] == pytest.approx(0.85, abs=0.02)
    # At the target frequency α is exact (k_cage = α k_vr,n and Re k~_vr(f_n) = k_vr,n).
    s = ring_spectra(*design.build(), reference_hz=850.0)
    assert s.inputs["alpha"] == pytest.approx(0.3, rel=1e-12)


def test_the_natural_frequency_is_a_root_of_the_undamped_balance():
    ring, line = Design(kappa=0.7, beta=0.8).build()
    s = ring_spectra(ring, line)
    f = s.derived.f_n_target_hz
    k_vr = s.tuning.k_cage + s.tuning.g * s.tuning.k_sc * complex(s.tuning.h_n)
    k_b = line.k_b * (1 + 1j * line.eta_b)
    k_eff = (k_b * k_vr / (k_b + k_vr)).real
    assert (2 * math.pi * f) ** 2 * line.shaft_mass == pytest.approx(k_eff, rel=1e-10)


def test_a_table1_ring_written_from_its_data_sheet_evaluates():
    data = json.loads(TABLE1_RING.read_text())
    ring, line = Ring.from_dict(data["ring"]), Driveline.from_dict(data["driveline"])
    s = ring_spectra(ring, line)
    # Independent: the same ring written out from eqs 20, 42, 44, 3-4 on a fine grid.
    f = np.geomspace(300, 1000, 200_001)
    share = ring.link_stiffness / (ring.k_sc + ring.link_stiffness)
    kappa, k_sc = ring.kappa * math.sqrt(share), ring.k_sc * share
    x = 2j * math.pi * f * ring.capacitance * ring.resistance
    h = (1 + x) / (1 + (1 - kappa**2) * x)
    k_ring = ring.k_cage + k_sc * h / math.tan(math.radians(ring.link_angle)) ** 2
    k_b = line.k_b * (1 + 1j * line.eta_b)
    k_eff = k_b * k_ring / (k_b + k_ring)
    ft = k_eff / (k_eff - (2 * math.pi * f) ** 2 * line.shaft_mass)
    assert s.summary.peak_ft_db == pytest.approx(20 * np.log10(np.abs(ft).max()), abs=1e-6)
    checks = spectra_checks(s)
    assert {c.id for c in checks} == {c.id for c in design_checks(Design(capacitance=1e-6))}
    stiffer = next(c for c in checks if c.id == "ring_stiffer_than_bearing")
    assert stiffer.value == pytest.approx(s.built_ring_stiffness_at_fn.real / line.k_b)


@pytest.mark.parametrize("parts, match", [
    (dict(kappa=0.72, k_sc=68e6), r"ring needs k_cage \[N/m\]"),
    (dict(kappa=1.5, k_sc=68e6, k_cage=1e7, time_constant=1e-4), r"kappa must be in \[0.001"),
    (dict(kappa=0.7, k_sc=68e6, k_cage=1e7, capacitance=1e-6, resistance=100, inductance=1),
     "inductance is a part of the resonant shunt"),
    (dict(kappa=0.7, k_sc=68e6, k_cage=1e7, capacitance=1e-6, shunt="resonant",
          resistance=100), "inductance is needed by the resonant shunt"),
    (dict(kappa=0.7, k_sc=68e6, k_cage=1e7, resistance=100),
     "capacitance is needed by the resistive shunt"),
    (dict(kappa=0.7, k_sc=68e6, k_cage=1e7, capacitance=1e-6, shunt="negative_capacitance",
          resistance=100, negative_capacitance=0.5e-6), "past it the series −C_n makes"),
    (dict(kappa=0.7, k_sc=68e6, k_cage=1e7, colour=1), "ring has no part 'colour'"),
])
def test_a_wrong_ring_is_refused_by_name(parts, match):
    with pytest.raises(ValueError, match=match):
        Ring.from_dict(parts)


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "app", *args], capture_output=True,
                          text=True, timeout=120, cwd=cwd)


@pytest.mark.slow
def test_the_cli_evaluates_a_ring_file_and_its_own_export_round_trips(tmp_path):
    design = ["--capacitance", "1.6e-6", "--shunt", "negative_capacitance", "--k-bl", "8e7"]
    first = _cli("spectra", *design, "--output", str(tmp_path / "a.json"), cwd=ROOT)
    assert first.returncode == 0, first.stderr
    again = _cli("spectra", "--ring", str(tmp_path / "a.json"), cwd=ROOT)
    assert again.returncode == 0, again.stderr
    a, b = json.loads((tmp_path / "a.json").read_text()), json.loads(again.stdout)
    np.testing.assert_allclose(b["force_transmissibility"]["re"],
                               a["force_transmissibility"]["re"], rtol=1e-12)
    for name, value in a["summary"].items():
        assert b["summary"][name] == pytest.approx(value, rel=1e-12), name
    table1 = _cli("check", "--ring", str(TABLE1_RING), "--format", "text", cwd=ROOT)
    assert table1.returncode == 0, table1.stderr
    assert "ring as built is 0.4" in table1.stdout
    report = _cli("report", "--ring", str(TABLE1_RING), cwd=ROOT)
    assert report.returncode == 0, report.stderr
    assert "a ring given by its parts" in report.stdout and "k_bl" in report.stdout


@pytest.mark.slow
@pytest.mark.parametrize("extra, match", [
    (["--kappa", "0.5"], "--kappa is a design input; the ring of --ring is given by its parts"),
    (["--k-b", "2e8"], "--k-b: the ring file .* gives the driveline"),
])
def test_the_cli_says_which_option_a_ring_file_replaces(extra, match):
    out = _cli("spectra", "--ring", str(TABLE1_RING), *extra, cwd=ROOT)
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1
    assert out.stderr.startswith("vibring: error: ")
    import re
    assert re.search(match, out.stderr), out.stderr


@pytest.mark.slow
def test_a_ring_file_that_is_not_one_gets_one_line(tmp_path):
    for text in ("[1, 2]", "{not json", '{"ring": {"kappa": 0.7}}', "[" * 100_000):
        path = tmp_path / "ring.json"
        path.write_text(text)
        out = _cli("spectra", "--ring", str(path), cwd=ROOT)
        assert out.returncode == 2, (text[:20], out.stderr)
        assert "Traceback" not in out.stderr and len(out.stderr.strip().splitlines()) == 1
