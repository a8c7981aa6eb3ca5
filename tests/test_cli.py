"""The `vibring` command line: JSON and CSV round trips, checks, and bad input."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from vibring_core import Design, compute_spectra
from app.cli import main


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _strict_json(text):
    def no_constant(name):
        raise AssertionError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=no_constant)


def test_spectra_json_round_trip(capsys):
    code, out, err = _run(capsys, "spectra", "--kappa", "0.9", "--points", "301",
                          "--capacitance", "1e-6")
    assert code == 0 and err == ""
    data = _strict_json(out)
    ref = compute_spectra(Design(kappa=0.9, points=301, capacitance=1e-6))
    assert data["inputs"]["kappa"] == 0.9 and data["inputs"]["points"] == 301
    assert len(data["frequency_hz"]) == 301
    ft = np.array(data["force_transmissibility"]["re"]) + 1j * np.array(
        data["force_transmissibility"]["im"])
    np.testing.assert_array_equal(ft, ref.force_transmissibility)
    np.testing.assert_array_equal(data["power_mean_w"], ref.power_mean)
    for key in ("baseline_force_transmissibility", "dynamic_compliance_m_per_n",
                "stack_stiffness_n_per_m", "ring_stiffness_n_per_m", "stack_force_n",
                "stack_voltage_v"):
        assert len(data[key]["re"]) == len(data[key]["im"]) == 301
    for key in ("stack_loss_factor", "ring_loss_factor", "power_mean_w", "power_peak_w"):
        assert len(data[key]) == 301
    assert set(data["derived"]) >= {"m_s_kg", "f_n_target_hz", "k_vr_n_n_per_m", "rc_s",
                                    "eta_max", "eta_vr_max", "g", "k_n_n_per_m", "k_sc_n_per_m",
                                    "k_cage_n_per_m", "r_l_ohm"}
    assert data["summary"]["peak_ft_db"] == ref.summary.peak_ft_db
    assert set(data["summary"]) >= {"peak_ft_db", "peak_ft_frequency_hz", "baseline_peak_ft_db",
                                    "ft_reduction_db", "peak_ring_loss_factor",
                                    "peak_ring_loss_factor_frequency_hz", "peak_power_mean_w"}


def test_unbounded_baseline_is_null(capsys):
    code, out, _ = _run(capsys, "spectra", "--eta-b", "0", "--points", "11")
    data = _strict_json(out)
    assert code == 0
    assert data["summary"]["baseline_peak_ft_db"] is None
    assert data["summary"]["ft_reduction_db"] is None
    assert "r_l_ohm" not in data["derived"]


def test_spectra_csv(capsys, tmp_path):
    target = tmp_path / "s.csv"
    code, out, err = _run(capsys, "spectra", "--format", "csv", "--points", "51",
                          "--output", str(target))
    assert code == 0 and out == "" and err == ""
    lines = target.read_text().splitlines()
    header = lines[0].split(",")
    assert header[0] == "frequency_hz [Hz]"
    assert all("[" in h and h.endswith("]") for h in header)
    assert "power_mean_w [W]" in header and "force_transmissibility_re [-]" in header
    table = np.loadtxt(target, delimiter=",", skiprows=1)
    assert table.shape == (51, len(header))
    ref = compute_spectra(Design(points=51))
    np.testing.assert_array_equal(table[:, 0], ref.frequency_hz)
    np.testing.assert_array_equal(table[:, header.index("power_mean_w [W]")], ref.power_mean)


def test_check_json_and_text(capsys):
    code, out, _ = _run(capsys, "check", "--kappa", "0.96")
    checks = _strict_json(out)["checks"]
    assert code == 1, "a failed check gives exit status 1, for scripts to gate on"
    assert {c["id"]: c["status"] for c in checks}["coupling_realism"] == "fail"
    assert all(set(c) >= {"id", "status", "value", "limit", "message"} for c in checks)
    code, out, _ = _run(capsys, "check", "--format", "text", "--link-angle", "30")
    assert code == 0
    row = next(line for line in out.splitlines() if "link_angle_linearization" in line)
    assert row.startswith("WARN") and "Fig. 25" in row


@pytest.mark.parametrize("argv,pattern", [
    (["--kappa", "1.5"], r"kappa must be in \[0\.001, 0\.999\]; got 1.5"),
    (["--kappa", "nan"], r"kappa must be in \[0\.001, 0\.999\]; got nan"),
    (["--alpha", "inf"], r"alpha must be in \[0, 0\.99\]; got inf"),
    (["--beta", "abc"], r"--beta: must be a number in \[0\.01, 0\.999\]; got 'abc'"),
    (["--f-min", "20000"], r"f_min must be less than f_max=10000 Hz"),
    (["--points", "0"], r"points must be in \[2, 100000\]; got 0"),
    (["--points", "200000"], r"points must be in \[2, 100000\]; got 200000"),
    (["--points", "2.5"], r"--points: must be an integer in \[2, 100000\]; got '2.5'"),
    (["--link-angle", "90"], r"link_angle must be in \[0\.1, 89\.9\]; got 90"),
    (["--capacitance", "-1"], r"capacitance must be in \[1e-12, 1\]; got -1"),
    # Inside the ranges once declared, but not evaluable: now outside, with a clear message.
    (["--beta", "1e-300"], r"beta must be in \[0\.01, 0\.999\]; got 1e-300"),
    (["--f-nb", "1e-300"], r"f_nb must be in \[0\.1, 1e\+06\]; got 1e-300"),
    (["--kappa", "1e-300"], r"kappa must be in \[0\.001, 0\.999\]; got 1e-300"),
    (["--link-angle", "1e-300"], r"link_angle must be in \[0\.1, 89\.9\]; got 1e-300"),
    (["--capacitance", "5e-324"], r"capacitance must be in \[1e-12, 1\]; got 4\.94066e-324"),
])
@pytest.mark.parametrize("command", ["spectra", "check"])
def test_bad_input_exits_2_with_one_line(capsys, command, argv, pattern):
    code, out, err = _run(capsys, command, *argv)
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and re.search(pattern, err)


@pytest.mark.slow
def test_bad_input_in_a_real_process_has_no_traceback():
    for argv in (["spectra", "--kappa", "2"], ["check", "--beta", "x"], ["spectra", "--bogus"]):
        proc = subprocess.run([sys.executable, "-m", "app", *argv],
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2, argv
        assert proc.stdout == ""
        assert "Traceback" not in proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1
        assert proc.stderr.startswith("vibring: error:")


@pytest.mark.slow
def test_valid_output_never_holds_nan_or_infinity():
    proc = subprocess.run([sys.executable, "-m", "app", "spectra", "--eta-b", "0",
                           "--kappa", "0.01", "--points", "2001"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    assert "NaN" not in proc.stdout and "Infinity" not in proc.stdout
    _strict_json(proc.stdout)


# -- the command line's edges (hostile or odd input) -----------------------------------------------
@pytest.mark.parametrize("argv,pattern", [
    (["--kappa", "٠.٧"], r"--kappa: must be a number in \[0\.001, 0\.999\]; got '٠\.٧'"),
    (["--points", "٣٠٠"], r"--points: must be an integer in \[2, 100000\]; got '٣٠٠'"),
    (["--points", "1_000"], r"--points: must be an integer in \[2, 100000\]; got '1_000'"),
    (["--kappa", "0.5_0"], r"--kappa: must be a number in \[0\.001, 0\.999\]; got '0\.5_0'"),
    (["--kappa", "0x1"], r"--kappa: must be a number in \[0\.001, 0\.999\]; got '0x1'"),
    (["--kappa", "-nan"], r"kappa must be in \[0\.001, 0\.999\]; got nan"),
    (["--kappa", "-inf"], r"kappa must be in \[0\.001, 0\.999\]; got -inf"),
    (["--alpha", "-0.5"], r"alpha must be in \[0, 0\.99\]; got -0\.5"),
])
def test_only_plain_ascii_numbers_are_accepted(capsys, argv, pattern):
    code, out, err = _run(capsys, "spectra", *argv)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and re.search(pattern, err), err


def test_a_huge_bad_value_is_not_echoed_whole(capsys):
    code, _, err = _run(capsys, "spectra", "--kappa", "x" * 100_000)
    assert code == 2
    assert len(err) < 200 and "(100000 characters)" in err


def test_an_empty_output_path_is_refused(capsys):
    code, out, err = _run(capsys, "spectra", "--points", "11", "--output", "")
    assert code == 2 and out == ""
    assert "--output must be a file path; got ''" in err


@pytest.mark.parametrize("where", ["/dev/full", "{tmp}", "{tmp}/missing/out.json"])
def test_a_failed_write_exits_2_naming_the_option_and_the_path(capsys, tmp_path, where):
    target = where.format(tmp=tmp_path)
    code, out, err = _run(capsys, "spectra", "--points", "11", "--output", target)
    assert code == 2 and out == ""
    assert err.startswith(f"vibring: error: --output {target}") and len(err.splitlines()) == 1


def test_a_failed_write_keeps_the_existing_file(tmp_path, monkeypatch, capsys):
    """A disk filling mid-write once left truncated JSON where a good file was: the new text
    goes to a file beside it and is renamed over it only once it is whole."""
    target = tmp_path / "spectra.json"
    target.write_text("the good old file\n")
    import os

    real_open = os.fdopen

    def failing_fdopen(fd, *args, **kwargs):
        fh = real_open(fd, *args, **kwargs)

        class Wrapper:
            def __enter__(self):
                return self

            def __exit__(self, *exc):
                fh.close()
                return False

            def write(self, text):
                fh.write(text[: len(text) // 2])
                raise OSError(28, "No space left on device")

            def flush(self):
                fh.flush()

            def fileno(self):
                return fh.fileno()
        return Wrapper()

    monkeypatch.setattr(os, "fdopen", failing_fdopen)
    code, _, err = _run(capsys, "spectra", "--points", "11", "--output", str(target))
    assert code == 2 and "No space left on device" in err and "not changed" in err
    assert target.read_text() == "the good old file\n"
    assert [p.name for p in tmp_path.iterdir()] == ["spectra.json"], "no temporary left"


def test_the_output_file_is_replaced_whole(tmp_path, capsys):
    target = tmp_path / "s.json"
    target.write_text("x" * 10_000_000)
    code, _, _ = _run(capsys, "spectra", "--points", "11", "--output", str(target))
    assert code == 0
    _strict_json(target.read_text())


def test_check_exits_0_when_no_check_fails(capsys):
    code, out, _ = _run(capsys, "check")
    assert code == 0
    assert all(c["status"] != "fail" for c in _strict_json(out)["checks"])


@pytest.mark.slow
def test_snapshot_without_playwright_says_what_to_install(tmp_path):
    code = ("import sys; sys.modules['playwright'] = None; sys.modules['playwright.sync_api'] = "
            f"None; from app.cli import main; sys.exit(main(['snapshot', '--output', "
            f"{str(tmp_path)!r}]))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2
    assert "pip install" in proc.stderr and "chromium" in proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_a_device_is_written_to_not_replaced(capsys, tmp_path):
    """The write-beside-and-rename path is for files: /dev/null stays a device."""
    import os
    import stat

    code, _, err = _run(capsys, "spectra", "--points", "11", "--output", "/dev/null")
    assert code == 0, err
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    import threading

    got = []

    def read():
        with open(fifo, encoding="utf-8") as fh:
            got.append(fh.read())

    reader = threading.Thread(target=read)
    reader.start()
    code, _, _ = _run(capsys, "spectra", "--points", "11", "--output", str(fifo))
    reader.join(timeout=10)
    assert code == 0 and stat.S_ISFIFO(os.stat(fifo).st_mode)
    _strict_json(got[0])


def test_the_check_table_has_units_and_its_limits_agree_with_its_messages(capsys):
    """Issue 28 #11: the text table had no unit column, its limit column said 300 where the
    message said "the 375 N preload" (and 0.2 against "its 0.25 W rating"), and the derating
    was never explained."""
    from vibring_core.checks import DERATING_NOTE

    assert main(["check", "--capacitance", "1.6e-6", "--format", "text"]) in (0, 1)
    out = capsys.readouterr().out.splitlines()
    assert out[1].split()[:6] == ["status", "check", "value", "limit", "margin", "unit"]
    rows = {line.split()[1]: line for line in out[2:] if line[:4] in ("PASS", "WARN", "FAIL",
                                                                    "INFO")}
    words = rows["stack_compression"].split()
    assert (words[3], words[5]) == ("300", "N")
    # The margin column: the limit minus the value, in the unit column's unit.
    assert float(words[4]) == pytest.approx(300.0 - float(words[2]), rel=1e-3)
    assert "375 N preload (limit 300 N: derated)" in rows["stack_compression"]
    words = rows["resistor_power"].split()  # the explorer's units by default (--units)
    assert (words[3], words[5]) == ("200", "mW")
    assert "250 mW rating (limit 200 mW: derated)" in rows["resistor_power"]
    assert out[-1] == DERATING_NOTE and "80% of the stack preload" in DERATING_NOTE


def test_options_take_a_unit_after_the_number(capsys):
    """Issue 28 #6: the CLI takes its inputs in SI or with the unit written after the number
    (the explorer's unit, or SI's), so 1.6uF and 1.6e-6 are the same design; a unit the
    input does not take is refused naming the units it does."""
    import json

    from vibring_core.links import parse_quantity

    p = Design.param
    assert parse_quantity("1.6uF", p["capacitance"]) == 1.6e-6
    assert parse_quantity("1.6 µF", p["capacitance"]) == parse_quantity("1.6e-6F",
                                                                        p["capacitance"])
    assert parse_quantity("49N/um", p["link_stiffness"]) == 49e6
    assert parse_quantity("1e6", p["capacitance"]) == 1e6  # an exponent is not a unit
    with pytest.raises(ValueError, match=r"unit must be F or µF \(u for µ\); got 'mF'"):
        parse_quantity("1.6mF", p["capacitance"])
    with pytest.raises(ValueError, match=r"must be a number; got '0.7x'"):
        parse_quantity("0.7x", p["kappa"])  # a dimensionless input: a plain number
    assert main(["spectra", "--capacitance", "1.6uF", "--k-bl", "49N/um", "--points",
                 "11"]) == 0
    with_units = json.loads(capsys.readouterr().out)
    assert main(["spectra", "--capacitance", "1.6e-6", "--k-bl", "4.9e7", "--points",
                 "11"]) == 0
    assert json.loads(capsys.readouterr().out) == with_units
    assert main(["check", "--capacitance", "1.6mF"]) == 2
    assert capsys.readouterr().err == ("vibring: error: argument --capacitance: unit must be "
                                       "F or µF (u for µ); got 'mF'\n")
    # A sweep axis takes units on its ends and its list values.
    assert main(["sweep", "--capacitance", "1uF:2uF:2", "--points", "11"]) == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if not line.startswith("#")]
    assert [float(r.split(",")[0]) for r in rows[1:]] == [1e-6, 2e-6]


def test_a_reader_that_stops_early_is_no_error():
    """`vibring sweep ... | head`: the pipe closes; the CLI said "internal error"."""
    proc = subprocess.run(f"{sys.executable} -m app sweep --kappa 0.1:0.9:2000 | head -n 1",
                          shell=True, capture_output=True, text=True, timeout=120)
    assert proc.stdout.startswith("# ") and proc.stderr == "", proc.stderr
