"""Load-frame records → the prototype's parts (vibring_core.loadframe): reduction, recovery,
honest standard errors, identifiability, and every way a record can be broken."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vibring_core.loadframe import RecordError, identify, read_record, read_records, \
    reduce_dwell, setup_stiffness
from vibring_core.loadframe.records import parse_bytes, parse_record
from vibring_core.loadframe.synthetic import TestPlan, campaign_records, record_text, \
    write_campaign
from vibring_core.ring import Ring
from vibring_core.study import ring_spectra

ROOT = Path(__file__).resolve().parents[1]
PARTS = ("k_cage", "k_sc", "k_bl", "kappa", "capacitance", "eta_cage")
ETA_CAGE = 0.02


@pytest.fixture(scope="module")
def table1_prototype():
    """The Table 1 ring with Table 8's Con10b links (docs/examples/table1-ring.json): the
    prototype whose parts the synthetic campaign hides."""
    return Ring.from_dict(json.loads((ROOT / "docs/examples/table1-ring.json").read_text())
                          ["ring"])


def _truth(ring):
    return dict(k_cage=ring.k_cage, k_sc=ring.k_sc, k_bl=ring.link_stiffness,
                kappa=ring.kappa, capacitance=ring.capacitance, eta_cage=ETA_CAGE)


@pytest.fixture(scope="module")
def phase2_campaign(table1_prototype):
    """The issue's campaign (Sec. 4.3's plan): cage, blocked, short, open and three
    resistors, 15 dwells each at 20 kHz with 1 % noise, 1 % drift and distortion, a 200 N
    preload."""
    return campaign_records(table1_prototype, seed=11, eta_cage=ETA_CAGE)


# -- the model the tests are fitted with is the ring's one response ---------------------------
@pytest.mark.parametrize("shunt, parts", [
    ("resistive", {"resistance": 140.0}),
    ("resonant", {"resistance": 30.0, "inductance": 0.05}),
])
def test_a_ring_test_measures_the_ring_stiffness_the_study_evaluates(table1_prototype, shunt,
                                                                       parts):
    ring = Ring(**{**table1_prototype.to_dict(), "shunt": shunt, **parts})
    f = np.geomspace(20.0, 2000.0, 40)
    study = ring_spectra(ring, ring_spectra_line(), frequency_hz=f).ring_stiffness
    frame = setup_stiffness("ring", f, shunt=shunt, k_cage=ring.k_cage, k_sc=ring.k_sc,
                            k_bl=ring.link_stiffness, kappa=ring.kappa,
                            capacitance=ring.capacitance, link_angle=ring.link_angle, **parts)
    np.testing.assert_allclose(frame, study, rtol=1e-12)


def ring_spectra_line():
    from vibring_core.ring import Driveline

    return Driveline()


def test_short_open_and_blocked_are_the_limits_of_eq_20(table1_prototype):
    r = table1_prototype
    common = dict(k_cage=r.k_cage, k_sc=r.k_sc, kappa=r.kappa, capacitance=r.capacitance,
                  link_angle=45.0)
    f = np.array([50.0])
    tiny = setup_stiffness("ring", f, shunt="resistive", resistance=1e-9, **common)
    huge = setup_stiffness("ring", f, shunt="resistive", resistance=1e12, **common)
    assert setup_stiffness("ring", f, shunt="short", **common) == pytest.approx(tiny, rel=1e-9)
    assert setup_stiffness("ring", f, shunt="open", **common) == pytest.approx(huge, rel=1e-6)
    # G = cot²45° = 1: rigid blocks put the links alone in the stack's place.
    assert setup_stiffness("blocked", f, k_cage=r.k_cage, k_bl=r.link_stiffness,
                           link_angle=45.0) == pytest.approx(r.k_cage + r.link_stiffness)


# -- one dwell ---------------------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(k_re=st.floats(1e5, 1e9), eta=st.floats(0.0, 0.5), f=st.floats(5.0, 2000.0),
       phase=st.floats(0.0, 6.28), cycles=st.floats(3.2, 30.0), drift=st.floats(-1.0, 1.0),
       preload=st.floats(-500.0, 500.0))
def test_a_clean_dwell_gives_back_its_stiffness(k_re, eta, f, phase, cycles, drift, preload):
    """Non-integer cycles, a preload and a linear drift: the fit takes them out exactly."""
    rate = 40.0 * f
    t = np.arange(int(cycles * rate / f)) / rate
    x0 = 1e-6
    k = k_re * (1 + 1j * eta)
    x = (x0 * np.exp(1j * (2 * np.pi * f * t + phase))).real + 3e-7 + drift * 1e-7 * t / t[-1]
    force = (k * x0 * np.exp(1j * (2 * np.pi * f * t + phase))).real + preload \
        + drift * 5.0 * t / t[-1]
    d = reduce_dwell(t, f, force, x)
    assert d.stiffness == pytest.approx(k, rel=1e-8, abs=1e-8 * abs(k))
    assert d.loss_factor == pytest.approx(eta, abs=1e-8)
    assert d.energy_per_cycle_j == pytest.approx(math.pi * k.imag * x0 ** 2, rel=1e-7,
                                                 abs=1e-8 * math.pi * abs(k) * x0 ** 2)
    assert d.stiffness_level_db == pytest.approx(20 * math.log10(abs(k)), abs=1e-9)


def test_a_dwell_measures_its_distortion_and_noise():
    rng = np.random.default_rng(0)
    f, rate = 100.0, 20e3
    t = np.arange(4000) / rate
    w = 2 * np.pi * f
    x = 1e-6 * np.cos(w * t) + 1e-8 * rng.standard_normal(t.size)  # 1 % noise
    force = 40.0 * np.cos(w * t) + 2.0 * np.cos(2 * w * t)  # 5 % second harmonic
    d = reduce_dwell(t, f, force, x)
    assert d.distortion == pytest.approx(0.05, rel=1e-6)
    # The displacement's SNR: RMS 1e-6/√2 against 1e-8 noise, 37 dB.
    assert d.snr_db == pytest.approx(20 * math.log10(1e-6 / math.sqrt(2) / 1e-8), abs=0.5)
    assert d.cycles == pytest.approx(20.0, abs=0.01) and d.samples == 4000


# -- the identification ------------------------------------------------------------------------
def test_the_campaign_gives_back_every_part_within_2_percent(phase2_campaign,
                                                              table1_prototype):
    fit = identify(phase2_campaign)
    truth = _truth(table1_prototype)
    for name in PARTS:
        p = fit.parameters[name]
        assert fit.identifiable[name], name
        assert p["value"] == pytest.approx(truth[name], rel=0.02), name
        assert abs(p["value"] - truth[name]) < 4 * p["std"], name
    assert 0.8 < fit.chi2_reduced < 1.25
    # The calibrated ring is a Ring, the parts as identified.
    assert fit.ring.k_sc == fit.parameters["k_sc"]["value"]
    assert fit.ring.link_stiffness == fit.parameters["k_bl"]["value"]
    corr = np.array(fit.correlation["matrix"])
    np.testing.assert_allclose(np.diag(corr), 1.0, atol=1e-9)
    assert np.all(np.abs(corr) <= 1.0 + 1e-9)


@pytest.mark.slow
def test_the_standard_errors_are_honest_across_20_seeds(table1_prototype):
    """|error| within 3 std for ≥ 95 % of the parts over 20 seeds (the issue's target), and
    the 1σ coverage near 68 %, neither too narrow nor inflated."""
    truth = _truth(table1_prototype)
    z = []
    for seed in range(20):
        fit = identify(campaign_records(table1_prototype, seed=100 + seed, eta_cage=ETA_CAGE))
        z += [(fit.parameters[n]["value"] - truth[n]) / fit.parameters[n]["std"]
              for n in PARTS]
    z = np.abs(np.array(z))
    assert np.mean(z < 3.0) >= 0.95
    assert 0.55 <= np.mean(z < 1.0) <= 0.85


@pytest.mark.slow
def test_one_shunted_test_says_what_it_cannot_tell_apart(table1_prototype):
    records = campaign_records(table1_prototype, plans=[TestPlan("ring", "resistive",
                                                                 resistance=140.0)], seed=3)
    fit = identify(records)
    for name in ("k_cage", "k_sc", "k_bl", "kappa"):
        assert not fit.identifiable[name], name
        assert fit.parameters[name]["std"] is None  # unbounded: not a large number
    assert fit.identifiable["capacitance"]
    found = {c["name"]: c for c in fit.combinations}
    assert found["ring_short_n_per_m"]["identified"]
    short = table1_prototype.k_cage + table1_prototype.g * table1_prototype.stack_as_seen()[1]
    assert found["ring_short_n_per_m"]["value"] == pytest.approx(short, rel=0.01)
    assert not found["stack_seen_n_per_m"]["identified"]
    assert fit.notes and "not identifiable from these tests" in fit.notes[0]
    assert "ring_short_n_per_m" in fit.notes[0]


def test_fixed_parts_keep_the_start_ring_s_values(phase2_campaign, table1_prototype):
    start = Ring(**{**table1_prototype.to_dict(), "k_cage": 11e6})
    fit = identify(phase2_campaign, free=["k_sc", "kappa", "capacitance"], start=start)
    assert fit.parameters["k_cage"] == {**fit.parameters["k_cage"], "value": 11e6,
                                        "free": False, "std": None}
    # The start ring's circuit (its 140 Ω resistor) is the calibrated ring's.
    assert fit.ring.resistance == 140.0 and "as built" in fit.circuit_note
    with pytest.raises(ValueError, match=r"^free part 'k_foo' is not one of k_cage, k_sc"):
        identify(phase2_campaign, free=["k_foo"])


def test_reduced_records_without_scatter_get_it_from_the_fit(table1_prototype):
    """Already-reduced rows: without a std column each record's scatter comes from its own
    residuals, so the error bars still cover the truth."""
    rng = np.random.default_rng(5)
    f = np.geomspace(20, 1000, 15)
    texts = []
    for plan in (TestPlan("cage"), TestPlan("blocked"), TestPlan("ring", "short"),
                 TestPlan("ring", "open"), TestPlan("ring", "resistive", resistance=140.0)):
        k = setup_stiffness(plan.test, f, shunt=plan.shunt, resistance=plan.resistance,
                            **{**_truth(table1_prototype), "link_angle": 45.0})
        k = k * (1 + 1e-3 * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)))
        head = [f"# test: {plan.test}", "# link_angle_deg: 45"]
        if plan.shunt:
            head.append(f"# shunt: {plan.shunt}")
        if plan.resistance:
            head.append(f"# resistance_ohm: {plan.resistance}")
        rows = [f"{a:.9g},{b.real:.9g},{b.imag:.9g}" for a, b in zip(f, k)]
        texts.append("\n".join([*head, "frequency_hz,stiffness_real_n_per_m,"
                                "stiffness_imag_n_per_m", *rows]))
    records = [parse_record(f"r{i}.csv", t) for i, t in enumerate(texts)]
    assert not any(r.scatter_measured for r in records)
    fit = identify(records)
    truth = _truth(table1_prototype)
    for name in ("k_cage", "k_sc", "k_bl", "kappa", "capacitance"):
        p = fit.parameters[name]
        assert p["value"] == pytest.approx(truth[name], rel=0.02), name
        assert abs(p["value"] - truth[name]) < 4 * p["std"], name


# -- files -------------------------------------------------------------------------------------
def test_written_records_read_back_as_the_same_campaign(tmp_path, table1_prototype):
    plans = [TestPlan("cage"), TestPlan("ring", "resistive", resistance=140.0)]
    paths = write_campaign(tmp_path, table1_prototype, plans, np.array([50.0, 200.0]), seed=2)
    records = read_records(paths)
    memory = campaign_records(table1_prototype, plans, np.array([50.0, 200.0]), seed=2)
    for a, b in zip(records, memory):
        assert a.label == b.label
        np.testing.assert_allclose(a.stiffness, b.stiffness, rtol=1e-6)
    assert records[1].label == "ring, resistive 140 Ω"
    assert records[1].dwells[0].voltage_per_displacement is not None


def test_a_tdms_record_reads_as_its_csv(tmp_path, table1_prototype):
    nptdms = pytest.importorskip("nptdms")
    plan = TestPlan("ring", "resistive", resistance=140.0)
    text = record_text(table1_prototype, plan, np.array([40.0, 300.0]), seed=4)
    csv = parse_record("r.csv", text)
    lines = text.splitlines()
    head = [ln for ln in lines if ln.startswith("#")]
    names = lines[len(head)].split(",")
    data = np.loadtxt(lines[len(head) + 1:], delimiter=",")
    props = {ln[1:].split(":", 1)[0].strip(): ln.split(":", 1)[1].strip() for ln in head}
    group = nptdms.GroupObject("test", properties=props)
    channels = [nptdms.ChannelObject("test", n, data[:, i]) for i, n in enumerate(names)]
    with nptdms.TdmsWriter(str(tmp_path / "r.tdms")) as writer:
        writer.write_segment([group, *channels])
    tdms = read_record(tmp_path / "r.tdms")
    assert tdms.label == csv.label
    np.testing.assert_allclose(tdms.stiffness, csv.stiffness, rtol=1e-12)


GOOD_HEAD = "# test: ring\n# shunt: resistive\n# resistance_ohm: 140\n# link_angle_deg: 45\n"


def _dwell_rows(f=100.0, n=1000, rate=20e3, clip=None):
    t = np.arange(n) / rate
    x = 1e-6 * np.cos(2 * np.pi * f * t)
    force = 40.0 * np.cos(2 * np.pi * f * t + 0.1)
    if clip is not None:
        force = np.minimum(force, clip)
    return [f"{f:g},{a:.9g},{b:.9g},{c:.9g}" for a, b, c in zip(t, force, x)]


COLS = "frequency_hz,time_s,force_n,displacement_m"


@pytest.mark.parametrize("text, match", [
    ("# link_angle_deg: 45\n" + COLS + "\n1,2,3,4\n", r"^r\.csv: header: no '# test:' line"),
    ("# test: shaker\n# link_angle_deg: 45\n" + COLS + "\n",
     r"'# test: shaker' is not a set-up; give one of ring, cage, blocked"),
    ("# test: ring\n# shunt: resistive\n# link_angle_deg: 45\n" + COLS + "\n",
     r"the resistive shunt needs '# resistance_ohm:'"),
    ("# test: cage\n# link_angle_deg: 95\n" + COLS + "\n",
     r"'# link_angle_deg: 95' must be a number in \[0\.1, 89\.9\] deg"),
    ("# test: cage\n# link_angle_deg: 45\n# resistance_ohm: 3\n" + COLS + "\n",
     r"'# resistance_ohm:' is not a part of a cage test"),
    (GOOD_HEAD + "frequency_hz,time_s,force_n\n1,2,3\n",
     r"^r\.csv: line 5: missing column displacement_m"),
    (GOOD_HEAD + COLS + ",temperature_c\n", r"line 5: unknown column 'temperature_c'"),
    (GOOD_HEAD + COLS + "\n" + "\n".join(_dwell_rows()[:3]) + "\n100,0.5,abc,1e-6\n",
     r"^r\.csv: line 9: 'abc' in column 3 is not a number"),
    (GOOD_HEAD + COLS + "\n100,0,1\n", r"line 6: 3 values where the header names 4"),
    (GOOD_HEAD + COLS + "\n100,0,nan,1e-6\n", r"line 6: a value is NaN or infinite"),
    (GOOD_HEAD + COLS + "\n" + "\n".join(_dwell_rows()[:5] + ["100,0.0001,1,1e-6"]
                                         + _dwell_rows()[6:]) + "\n",
     r"line 11: time goes backwards or repeats"),
    (GOOD_HEAD + COLS + "\n" + "\n".join(_dwell_rows(n=300)) + "\n",
     r"the dwell at 100 Hz \(lines 6-305\): holds 1\.5 cycles; a dwell needs at least 3"),
    (GOOD_HEAD + COLS + "\n" + "\n".join(_dwell_rows(clip=35.0)) + "\n",
     r"^r\.csv: channel force_n: clipped at 35 in the dwell at 100 Hz"),
    (GOOD_HEAD + COLS + "\n" + "\n".join(_dwell_rows() + _dwell_rows(200.0)
                                         + _dwell_rows()) + "\n",
     r"line 2006: rows of 100 Hz appear again after line 1005"),
    (GOOD_HEAD + COLS + "\n", r"no data rows after the header"),
    ("# test: cage\n# test: ring\n", r"line 2: '# test:' is given twice"),
])
def test_a_broken_record_is_refused_with_what_to_fix(text, match):
    with pytest.raises(RecordError, match=match):
        parse_record("r.csv", text)


def test_no_row_is_dropped_silently():
    """Blank lines are not rows; every other line is a row or a refusal, and a dwell counts
    every row it was given."""
    rows = _dwell_rows()
    text = GOOD_HEAD + COLS + "\n" + "\n".join(rows[:200]) + "\n\n" + "\n".join(rows[200:])
    record = parse_record("r.csv", text)
    assert record.dwells[0].samples == len(rows)
    assert record.dwells[0].lines == (6, 6 + len(rows))


def test_a_file_too_large_or_not_text_is_refused(tmp_path, monkeypatch):
    from vibring_core.loadframe import records

    path = tmp_path / "big.csv"
    path.write_text(GOOD_HEAD + COLS + "\n" + "\n".join(_dwell_rows()) + "\n")
    monkeypatch.setattr(records, "RECORD_MAX_BYTES", 1000)
    with pytest.raises(RecordError, match=r"^big\.csv: 0 MB, over the 0 MB a record may hold"):
        read_record(path)
    with pytest.raises(RecordError, match=r"^u\.csv: byte 2: not UTF-8 text"):
        parse_bytes("u.csv", b"# \xff\xfe")
    with pytest.raises(RecordError, match=r"^gone\.csv: cannot read it"):
        read_record(tmp_path / "gone.csv")


def test_a_campaign_is_one_ring(table1_prototype):
    a = campaign_records(table1_prototype, [TestPlan("cage")], np.array([50.0]))
    other = Ring(**{**table1_prototype.to_dict(), "link_angle": 30.0})
    b = campaign_records(other, [TestPlan("cage")], np.array([50.0]))
    with pytest.raises(RecordError, match=r"link_angle_deg 30 differs from cage\.csv's 45"):
        identify(a + b)
