"""Every job is bounded (the hostile-input issue, round 2): large jobs run in chunks in
bounded memory or are refused up front with the limit and the size asked for, never a
MemoryError or an "internal error". The CLI runs under an address-space limit."""

import json
import resource
import subprocess
import sys

import numpy as np
import pytest

from app.ui.tolerances import PAGE_BUILD_POINTS, Request, page_cost_error
from vibring_core import Design, sweep, tolerance
from vibring_core import tolerancing
from vibring_core.design_space import MAX_DESIGNS, sample

GIB = 1 << 30


def _vibring(argv, address_space=2 * GIB, timeout=240):
    """``python -m app ARGV`` with its address space limited (RLIMIT_AS)."""
    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (address_space, address_space))
    return subprocess.run([sys.executable, "-m", "app", *argv], capture_output=True,
                          text=True, timeout=timeout, preexec_fn=limit)


@pytest.mark.slow
def test_twenty_thousand_builds_run_in_two_gib(tmp_path):
    """20 000 builds × 2001 points were ~0.6 GB an array (MemoryError under 2 GiB, then
    "internal error"); in chunks they run, every build counted."""
    out = tmp_path / "t.json"
    proc = _vibring(["tolerance", "--capacitance", "1.6e-6", "--spread",
                     "capacitance=normal:0.05", "--n", "20000", "--output", str(out)])
    assert proc.returncode == 0, proc.stderr
    result = json.loads(out.read_text())
    assert result["n"] == 20000
    low, mid, high = result["percentiles"]["peak_ft_db"]
    assert low < mid < high


@pytest.mark.parametrize("argv,pattern", [
    (["sweep", "--kappa", "0.1:0.9:100000000"],
     r"--kappa: N of START:STOP:N must be an integer in \[1, 1000000\] \(the most designs "
     r"one sweep evaluates\); got '100000000'"),
    (["sweep", "--kappa", "0.1:0.9:1e9"], r"N of START:STOP:N must be an integer in \[1, "),
    (["sweep", "--kappa", "0.1:0.9:100000", "--alpha", "0:0.5:100000"],
     r"sweep: 10,000,000,000 designs asked for; at most 1,000,000 in one sweep"),
    (["tolerance", "--spread", "kappa=normal:0.01", "--n", "1000001"],
     r"n must be an integer in \[1, 1000000\]; got 1000001"),
])
@pytest.mark.slow
def test_oversized_jobs_are_refused_up_front(argv, pattern):
    import re

    proc = _vibring(argv, address_space=1 * GIB, timeout=60)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert re.search(pattern, proc.stderr), proc.stderr
    assert "internal error" not in proc.stderr and "Traceback" not in proc.stderr


def test_sweep_and_sample_refuse_more_than_the_most_designs():
    with pytest.raises(ValueError, match=r"^sweep: 1,001,000 designs asked for; at most "
                                         r"1,000,000 in one sweep"):
        sweep(Design(), kappa=np.linspace(0.3, 0.9, 1001), alpha=np.linspace(0, 0.5, 1000))
    with pytest.raises(ValueError, match=r"^sample: 1,000,001 designs asked for"):
        sample(Design(), kappa=np.full(MAX_DESIGNS + 1, 0.7))


@pytest.mark.parametrize("design,spreads", [
    (Design(capacitance=1.6e-6), {"capacitance": ("normal", 0.05), "kappa": ("normal", 0.02)}),
    (Design(capacitance=1.6e-6, shunt="resonant"), {"capacitance": ("normal", 0.05)}),
    (Design(), {"k_b": ("uniform", 0.1), "eta_b": ("normal", 0.2)}),
])
def test_chunked_tolerance_equals_one_chunk(design, spreads, monkeypatch):
    """The chunks change nothing: 7 builds a chunk against all 300 at once, bit for bit."""
    whole = tolerance(design, spreads, n=300, seed=5, target_peak_ft_db=20.0)
    monkeypatch.setattr(tolerancing, "CHUNK_VALUES", 7 * design.points)
    assert tolerancing.chunk_rows(design.points) == 7
    chunked = tolerance(design, spreads, n=300, seed=5, target_peak_ft_db=20.0)
    assert list(chunked.metrics) == list(whole.metrics)
    for name, values in whole.metrics.items():
        np.testing.assert_array_equal(chunked.metrics[name], values, err_msg=name)
    np.testing.assert_array_equal(chunked.ft_db_bands, whole.ft_db_bands)
    assert (chunked.yield_sound, chunked.yield_target) == (whole.yield_sound, whole.yield_target)


def test_bands_come_from_the_first_band_builds(monkeypatch):
    """Beyond :data:`BAND_BUILDS` the bands are those of the first builds (the metrics and
    yields of all): the same bands as a run of only that many builds."""
    monkeypatch.setattr(tolerancing, "BAND_BUILDS", 60)
    spreads = {"kappa": ("normal", 0.03)}
    many = tolerance(Design(), spreads, n=240, seed=2)
    first = tolerance(Design(), spreads, n=60, seed=2)
    np.testing.assert_array_equal(many.ft_db_bands, first.ft_db_bands)
    assert many.metrics["peak_ft_db"].size == 240
    np.testing.assert_array_equal(many.metrics["peak_ft_db"][:60], first.metrics["peak_ft_db"])


def test_tolerance_reports_progress_per_chunk(monkeypatch):
    monkeypatch.setattr(tolerancing, "CHUNK_VALUES", 40 * Design().points)
    seen = []
    tolerance(Design(), {"kappa": ("normal", 0.01)}, n=100, progress=lambda d, n: seen.append((d, n)))
    assert seen == [(40, 100), (80, 100), (100, 100)]


def test_the_page_bounds_builds_times_points():
    request = Request((("kappa", ("normal", 0.02)),), 20_000, 0, None)
    assert page_cost_error(Design(), request) is None  # 20 000 × 2001, the most
    big = Request(request.spreads, 100_000, 0, None)
    message = page_cost_error(Design(), big)
    assert message == ("builds: 100000 builds × 2001 frequency points is more than this page "
                       "evaluates (40,020,000 values); give at most 20000 builds here, or run "
                       "vibring tolerance for more")
    assert page_cost_error(Design(points=101), big) is None
    assert "× 3 circuits" in page_cost_error(Design(), request, circuits=3)
    assert PAGE_BUILD_POINTS // 2001 == 20000


@pytest.mark.parametrize("argv,message", [
    (["optimise", "--seed=-1"], "argument --seed: must be an integer in "
                                "[0, 9223372036854775807]; got '-1'"),
    (["tolerance", "--seed", "x", "--spread", "kappa=normal:0.01"],
     "argument --seed: must be an integer in [0, 9223372036854775807]; got 'x'"),
    (["optimise", "--target", "peak_ft_db<=nan"],
     "argument --target: target must be a finite number; got 'nan'"),
    (["optimise", "--target", "peak_ft_db>=inf"],
     "argument --target: target must be a finite number; got 'inf'"),
    (["serve", "--num-procs", "100000"], "argument --num-procs: must be an integer in [1, "),
    (["serve", "--num-procs", "0"], "argument --num-procs: must be an integer in [1, "),
])
def test_cli_slips_name_the_option_and_its_range(capsys, argv, message):
    """Each was taken silently or answered without the option's name before."""
    from app.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"vibring: error: {message}") and err.count("\n") == 1, err
