"""The batched core: sweep and sample equal compute_spectra and design_checks design by design."""

import math
import re

import numpy as np
import pytest
from hypothesis import assume, given, note, settings
from hypothesis import strategies as st

from test_declared_ranges import within
from test_properties import SETTINGS
from vibring_core import Design, compute_spectra, design_checks, sample, sweep
from vibring_core.batch import METRICS
from vibring_core.circuit import circuit_polynomials
from vibring_core.checks import STATUS_CODES, VERDICT_CODES, verdict
from vibring_core.design_space import CIRCUIT_METRICS, FREQUENCY_ERROR, sample_peak_ft

#: A numerically undamped peak: |FT| = 1e8.
UNDAMPED_DB = 160.0
#: Inputs the batched path varies in the property (the report's circuit; every number).
NUMERIC = [n for n, p in Design.input_parameters().items()
           if n not in ("shunt", "shunt_tuning", "frequency_tuning", "resistance",
                        "inductance", "negative_capacitance")]


def _expected(design):
    s = compute_spectra(design)
    return s.summary.to_dict(), design_checks(design, s)


#: The relative nudge of :func:`_sensitivity`: a few ulps of each input.
NUDGE = 1e-15


def _sensitivity(design) -> dict:
    """How far each summary number of the one-design path moves, relative, when any one input
    moves by :data:`NUDGE` (a few ulps): the problem's own conditioning. Two correct ways of
    computing a number (numpy's fused multiply-adds on arrays against Python's complex
    arithmetic on one design) cannot agree closer than rounding errors of that size allow:
    at κ = 0.001 with a 1e13 N/m bearing the responses' polynomials cancel to 1e-9."""
    ref = compute_spectra(design).summary.to_dict()
    out = dict.fromkeys(ref, 0.0)
    for name, p in type(design).input_parameters().items():
        value = getattr(design, name)
        if isinstance(value, bool) or not isinstance(value, float) or value == 0.0:
            continue
        nudged = value * (1.0 + NUDGE)
        if nudged > p.bounds[1]:
            nudged = value * (1.0 - NUDGE)
        try:
            moved = compute_spectra(design.copy(**{name: nudged})).summary.to_dict()
        except ValueError:
            continue
        for key, a in ref.items():
            b = moved.get(key)
            if a is not None and b is not None and a != 0.0:
                out[key] = max(out[key], abs(b - a) / abs(a))
    return out


#: The circuit's ratios (:class:`~vibring_core.circuit.Polynomials`) whose maxima are peaks.
PEAK_RATIOS = {"peak_ft_frequency_hz": "ft_num", "peak_power_mean_frequency_hz": "power_num",
               "peak_stack_voltage_frequency_hz": "voltage_num"}


def _ratio_at(design, name, frequency_hz) -> float:
    """The circuit's ratio of frequency metric ``name`` at ``frequency_hz``."""
    s = compute_spectra(design)
    p = design.validate()
    polys = circuit_polynomials(s.tuning, p["capacitance"], s.circuit, p["f_in"])
    u = polys.scale * frequency_hz
    d = sum(c * u**k for k, c in enumerate(polys.den))
    return sum(c * u**k for k, c in enumerate(getattr(polys, PEAK_RATIOS[name]))) / abs(d)**2


def _assert_design(sw, index, design, rtol=1e-9, conditioned=False):
    """Every metric of design ``index`` of ``sw`` against the one-design path, every status and
    the verdict. ``conditioned``: a peak's tolerance widens with the conditioning of its
    evaluation (:func:`_sensitivity`: an undamped circuit, Q ~ 1e9, holds its peak to ~1e-7)."""
    summary, checks = _expected(design)
    widened = {}
    if conditioned:  # 1e-9, unless a few ulps of the inputs move the number more than 1e-12
        widened = {name: max(rtol, 1e3 * moved)
                   for name, moved in _sensitivity(design).items()}
    # Near an undamped pole (|FT| ~ 1e9 at 180 dB) |D|² cancels: both paths evaluate the
    # ratio to ~1e-16·|FT| relative only (an exact rational evaluation at their common peak
    # frequency lies between them), so the tolerance grows with |FT| there.
    peak = summary["peak_ft_db"]
    rtol = max(rtol, 1e-14 * 10 ** (peak / 20)) if peak is not None else rtol
    for name in METRICS:
        got, ref = sw.metrics[name][index], summary.get(name)
        if ref is None:
            assert math.isnan(got), name
        else:
            tol = max(widened.get(name, 0.0), rtol)
            # dB near 0: 1e-9 relative on the magnitude is 8.7e-9 dB, whatever the level; FTR
            # = |1 − k_cage/k~_vr| in [0, 1] cancels as α → 1: rounding-level absolute there
            absolute = (8.7 * tol if name.endswith("_db") else
                        1e-14 if name == "force_transfer_ratio_at_fn" else 0.0)
            if conditioned and name in PEAK_RATIOS and got != pytest.approx(ref, rel=tol):
                # A peak flat to rounding (a nearly uncoupled stack; a maximum at a band edge
                # zoomed on) has no frequency to 1e-9: the batch's must attain the peak there.
                at, peak_value = (_ratio_at(design, name, f) for f in (got, ref))
                assert at == pytest.approx(peak_value, rel=max(tol, 1e-12)), name
                continue
            assert got == pytest.approx(ref, rel=tol, abs=absolute), name
    if (peak is not None and peak > UNDAMPED_DB) or max(widened.values(), default=0) > 1e-9:
        # Beyond ~160 dB (|FT| > 1e8) float64 cannot evaluate the responses at their pole
        # (|D| is below the rounding of its terms): the peaks other than FT's are noise in
        # both paths, and so are the statuses judged on them. The metrics above still agree.
        # So with a peak whose evaluation is that ill-conditioned.
        return
    for c in checks:
        assert sw.metrics[f"status_{c.id}"][index] == STATUS_CODES[c.status], c.id
    assert sw.metrics["verdict"][index] == VERDICT_CODES[verdict(checks)]


@pytest.fixture(scope="module")
def kappa_alpha_map():
    """The issue's map: κ 0.3-0.95 × α 0-0.6 at η_b = 0.01."""
    return sweep(Design(eta_b=0.01), kappa=np.linspace(0.3, 0.95, 30),
                 alpha=np.linspace(0.0, 0.6, 20))


def test_sweep_is_the_outer_product_with_every_metric(kappa_alpha_map):
    sw = kappa_alpha_map
    assert list(sw.axes) == ["kappa", "alpha"] and sw.shape == (30, 20)
    assert sw.dims == ("kappa", "alpha")
    assert set(METRICS) <= set(sw.metrics) and "verdict" in sw.metrics
    assert sw.evaluated_in_batch == 600
    for i, j in [(0, 0), (29, 19), (7, 13), (22, 4)]:
        d = Design(eta_b=0.01, kappa=sw.axes["kappa"][i], alpha=sw.axes["alpha"][j])
        _assert_design(sw, (i, j), d)


def _draw_case(data, numeric, fixed=None, required=()):
    """A base design and paired columns drawn over the whole valid space of ``numeric``
    (``fixed`` inputs as given, ``required`` never None); ``None`` for a pair of bounds the
    draw leaves unordered or equal."""
    names = data.draw(st.lists(st.sampled_from(numeric), min_size=1, max_size=4, unique=True))
    n = data.draw(st.integers(1, 4))
    base = dict(fixed or {})
    value = lambda name: within(Design.param[name]).filter(  # noqa: E731
        lambda v: v is not None or name not in required)
    for name in numeric:
        if name not in names:
            base[name] = data.draw(value(name))
    columns = {name: [data.draw(within(Design.param[name]).filter(lambda v: v is not None))
                      for _ in range(n)] for name in names}
    for lo, hi in (("f_min", "f_max"), ("radial_load_nominal", "radial_load_max")):
        pairs = [sorted((columns.get(lo, [base.get(lo)] * n)[i],
                         columns.get(hi, [base.get(hi)] * n)[i])) for i in range(n)]
        if any(a == b for a, b in pairs):
            return None
        if lo in columns:
            columns[lo] = [a for a, _ in pairs]
        elif any(a != base[lo] for a, _ in pairs):
            return None
        if hi in columns:
            columns[hi] = [b for _, b in pairs]
        elif any(b != base[hi] for _, b in pairs):
            return None
    return base, columns, n


@pytest.mark.slow
@settings(SETTINGS, deadline=None)
@given(st.data())
def test_batched_metrics_equal_the_one_design_path(data):
    """Random designs over the whole valid space (band-edge and undamped peaks included):
    every metric to 1e-9, every status and the verdict equal; and the sensitivity chart's
    peak-FT-only path gives the sample's peak FT to 1e-12 dB (the same computation,
    without the other metrics)."""
    case = _draw_case(data, NUMERIC)
    if case is None:
        return
    base, columns, n = case
    design = Design(**base)
    note(f"design={design!r} columns={columns!r}")
    sw = sample(design, **columns)
    assert sw.evaluated_in_batch == n
    np.testing.assert_allclose(sample_peak_ft(design, **columns), sw.metrics["peak_ft_db"],
                               rtol=0, atol=1e-12)
    for i in range(n):
        d = design.copy(**{k: (int(v[i]) if k == "points" else v[i])
                           for k, v in columns.items()})
        _assert_design(sw, i, d)


@pytest.mark.parametrize("shunt,tuning", [("resonant", "rule"), ("resistive", "optimal")])
def test_peak_ft_alone_of_other_circuits_is_the_samples(shunt, tuning):
    design = Design(shunt=shunt, shunt_tuning=tuning, capacitance=1e-6)
    columns = {"kappa": [0.5, 0.7, 0.9]}
    np.testing.assert_allclose(sample_peak_ft(design, **columns),
                               sample(design, **columns).metrics["peak_ft_db"], rtol=1e-12)


def test_peak_ft_alone_in_chunks_is_the_same(monkeypatch):
    """Many designs go through in :func:`sample`'s chunks (bounded memory), with the same
    peaks as in one piece."""
    from vibring_core import design_space

    columns = {"kappa": np.linspace(0.3, 0.95, 7), "alpha": np.linspace(0.1, 0.4, 7)}
    whole = sample_peak_ft(Design(), **columns)
    monkeypatch.setattr(design_space, "CHUNK", 3)
    np.testing.assert_array_equal(sample_peak_ft(Design(), **columns), whole)
    np.testing.assert_allclose(whole, sample(Design(), **columns).metrics["peak_ft_db"],
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize("columns,message", [
    ({}, r"sample needs at least one column"),
    ({"kappa": [0.5, 0.7], "alpha": [0.3]}, r"equal lengths; got kappa: 2, alpha: 1"),
    ({"kappa": [0.5, 1.5]}, r"kappa"),
    ({"f_min": [10.0, 20000.0]}, r"f_min must be less than f_max"),
])
def test_peak_ft_alone_refuses_what_sample_refuses(columns, message):
    with pytest.raises(ValueError, match=message):
        sample(Design(), **columns)
    with pytest.raises(ValueError, match=message):
        sample_peak_ft(Design(), **columns)


#: The circuits of the batched circuit path (all but the report's, without optimal tuning).
BATCHED_CIRCUITS = [(s, t) for s in ("resistive", "resonant", "negative_capacitance")
                    for t in ("rule", "manual") if (s, t) != ("resistive", "rule")]


@pytest.mark.slow
@settings(SETTINGS, deadline=None)
@given(st.data())
def test_batched_circuits_equal_the_one_design_path(data):
    """Every other circuit with rule or manual tuning, random designs and random manual values
    over their whole ranges (split modes, undamped and band-edge peaks): every metric and the
    circuit's values to 1e-9, every status equal; a design the one-design path refuses (an
    undamped mode) is refused by the batch with the same message."""
    shunt, tuning = data.draw(st.sampled_from(BATCHED_CIRCUITS))
    manual = list(Design.MANUAL_VALUES[shunt]) if tuning == "manual" else []
    case = _draw_case(data, NUMERIC + manual, {"shunt": shunt, "shunt_tuning": tuning},
                      required=("capacitance", *manual))
    if case is None:
        return
    base, columns, n = case
    if shunt == "negative_capacitance" and tuning == "manual":
        c = np.broadcast_to(columns.get("capacitance", base.get("capacitance")), (n,))
        cn = np.broadcast_to(columns.get("negative_capacitance",
                                         base.get("negative_capacitance")), (n,))
        assume(bool(np.all(cn > c)))
    design = Design(**base)
    note(f"design={design!r} columns={columns!r}")
    designs = [design.copy(**{k: (int(v[i]) if k == "points" else v[i])
                              for k, v in columns.items()}) for i in range(n)]
    refused = []
    for d in designs:
        try:
            compute_spectra(d)
        except ValueError as exc:
            refused.append(str(exc))
    if refused:
        with pytest.raises(ValueError, match="^" + re.escape(refused[0]) + "$"):
            sample(design, **columns)
        return
    sw = sample(design, **columns)
    assert sw.evaluated_in_batch == n
    for i, d in enumerate(designs):
        _assert_design(sw, i, d, conditioned=True)
        summary = compute_spectra(d).summary.to_dict()
        for name in CIRCUIT_METRICS:
            if name == "ring_stiffness_zero_hz":  # a metric always; in the summary when found
                got, ref = sw.metrics[name][i], summary.get(name)
                assert math.isnan(got) if ref is None else got == pytest.approx(ref, rel=1e-9)
                continue
            assert (name in sw.metrics) == (name in summary), name
            if name in summary:
                assert sw.metrics[name][i] == pytest.approx(summary[name], rel=1e-12), name


def test_band_edge_and_undamped_peaks():
    """A band that stops below the resonance (the maximum on its edge) and the undamped
    baseline (η_b = 0): both as the one-design path gives them."""
    sw = sweep(Design(eta_b=0.0), f_max=[300.0, 2000.0], kappa=[0.5, 0.9])
    for i, f_max in enumerate((300.0, 2000.0)):
        for j, kappa in enumerate((0.5, 0.9)):
            _assert_design(sw, (i, j), Design(eta_b=0.0, f_max=f_max, kappa=kappa))
    assert sw.metrics["peak_ft_frequency_hz"][0, 0] == pytest.approx(300.0, rel=1e-12)
    assert np.isnan(sw.metrics["baseline_peak_ft_db"][1, 0])


@pytest.mark.slow
@pytest.mark.parametrize("tuning,batched", [("rule", 2), ("optimal", 0)])
def test_other_circuits_go_through_the_same_api(tuning, batched):
    """Rule (and manual) tuning on the batched path; optimal tuning, a search per design,
    design by design: the same metrics either way."""
    design = Design(capacitance=1.6e-6, shunt="resonant", shunt_tuning=tuning)
    sw = sample(design, kappa=[0.5, 0.9])
    assert sw.evaluated_in_batch == batched
    for i, k in enumerate((0.5, 0.9)):
        _assert_design(sw, i, design.copy(kappa=k))
        assert sw.metrics["shunt_inductance_h"][i] == pytest.approx(
            compute_spectra(design.copy(kappa=k)).summary.shunt_inductance_h, rel=1e-12)


def test_a_resonant_map_splits_the_mode_and_matches_design_by_design():
    """A κ × α map of the resonant rule (the explorer's map for that circuit): the split mode's
    larger peak, the frequency-shift check said as info, the inductor check judged."""
    design = Design(eta_b=0.01, capacitance=1.6e-6, shunt="resonant")
    sw = sweep(design, kappa=np.linspace(0.3, 0.95, 12), alpha=np.linspace(0.0, 0.6, 7))
    assert sw.evaluated_in_batch == 84
    assert np.all(sw.metrics["status_frequency_shift"] == STATUS_CODES["info"])
    assert np.all(sw.metrics["status_loss_factor_tuning"] == STATUS_CODES["info"])
    assert "status_inductor_buildability" in sw.metrics
    for i in range(0, 12, 3):
        for j in range(0, 7, 2):
            _assert_design(sw, (i, j), design.copy(kappa=sw.axes["kappa"][i],
                                                   alpha=sw.axes["alpha"][j]))


def test_a_manual_negative_capacitance_past_the_limit_is_refused():
    design = Design(capacitance=1.6e-6, shunt="negative_capacitance", shunt_tuning="manual",
                    resistance=100.0, negative_capacitance=2e-6)
    # c = 2/2.4 = 0.833 is past this ring's limit C₀/C = 0.878 (2/2.2 = 0.909 is not)
    with pytest.raises(ValueError, match=r"^negative_capacitance must be greater than C₀ = "
                                         r"0\.8781·C = 2\.107e-06 F.*got 2e-06$"):
        sample(design, capacitance=[1.6e-6, 2.2e-6, 2.4e-6])


def test_csv_and_xarray_hold_one_row_per_design(kappa_alpha_map, tmp_path):
    sw = kappa_alpha_map
    path = tmp_path / "map.csv"
    sw.to_csv(path)
    lines = path.read_text().splitlines()
    header = [line for line in lines if not line.startswith("#")]
    assert "# eta_b = 0.01" in lines
    assert len(header) == 1 + 600
    names = header[0].split(",")
    assert names[:2] == ["kappa", "alpha"] and "peak_ft_db" in names
    row = dict(zip(names, header[1 + 7 * 20 + 13].split(",")))
    assert float(row["peak_ft_db"]) == sw.metrics["peak_ft_db"][7, 13]
    assert float(row["kappa"]) == sw.axes["kappa"][7]
    xr = pytest.importorskip("xarray")
    ds = sw.to_xarray()
    assert isinstance(ds, xr.Dataset) and ds["peak_ft_db"].dims == ("kappa", "alpha")
    np.testing.assert_array_equal(ds["verdict"].values, sw.metrics["verdict"])
    assert ds.attrs["eta_b"] == 0.01 and ds.attrs["capacitance"] == "none"
    # Issue 28 #12: CF attributes, and the codes said (a legend line in the CSV).
    assert ds["peak_ft_db"].attrs == {"long_name": "peak ft db", "units": "dB"}
    assert ds["peak_power_mean_w"].attrs["units"] == "W"
    assert ds["kappa"].attrs["units"] == "1" and "coupling" in ds["kappa"].attrs["long_name"]
    assert ds["verdict"].attrs["flag_meanings"] == "sound sound_with_warnings not_sound"
    assert list(ds["status_reduction"].attrs["flag_values"]) == [0, 1, 2, 3]
    assert ds.attrs["Conventions"] == "CF-1.10"
    assert "# status_<check>: 0 pass, 1 warn, 2 fail, 3 info; verdict: 0 sound, 1 sound " \
           "with warnings, 2 not sound" in lines


def test_validation_names_the_parameter():
    d = Design()
    with pytest.raises(ValueError, match=r"^kappa must be in \[0\.001, 0\.999\]; got 1\.2$"):
        sweep(d, kappa=[0.5, 1.2])
    with pytest.raises(ValueError, match=r"^speed is not a design input"):
        sweep(d, speed=[1.0])
    with pytest.raises(ValueError, match=r"^shunt is a choice, not a number"):
        sweep(d, shunt=[1.0])
    with pytest.raises(ValueError, match=r"^kappa must be a 1-D array of at least one value"):
        sweep(d, kappa=[])
    with pytest.raises(ValueError, match=r"^sweep needs at least one axis"):
        sweep(d)
    with pytest.raises(ValueError, match=r"^sample columns must have equal lengths; got "
                                         r"kappa: 2, alpha: 3$"):
        sample(d, kappa=[0.5, 0.6], alpha=[0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match=r"^f_min must be less than f_max in every design"):
        sweep(d, f_min=[10.0, 20_000.0])
    with pytest.raises(ValueError, match=r"^points must be integers; got 2\.5$"):
        sweep(d, points=[2.5])
    with pytest.raises(ValueError, match=r"^radial_load_max must be at least "
                                         r"radial_load_nominal in every design"):
        sweep(d, radial_load_max=[300.0])


def test_vibring_sweep_writes_the_table(tmp_path, capsys):
    from app.cli import main

    out = tmp_path / "map.csv"
    assert main(["sweep", "--kappa", "0.3:0.95:4", "--alpha", "0,0.3", "--eta-b", "0.01",
                 "--output", str(out)]) == 0
    lines = [line for line in out.read_text().splitlines() if not line.startswith("#")]
    names = lines[0].split(",")
    rows = [dict(zip(names, line.split(","))) for line in lines[1:]]
    assert len(rows) == 8
    expected = sweep(Design(eta_b=0.01), kappa=np.linspace(0.3, 0.95, 4), alpha=[0.0, 0.3])
    assert [float(r["peak_ft_db"]) for r in rows] == expected.metrics["peak_ft_db"].ravel(
        ).tolist()
    assert [int(r["verdict"]) for r in rows] == expected.metrics["verdict"].ravel().tolist()
    # stdout without --output, the same table
    assert main(["sweep", "--kappa", "0.5,0.7"]) == 0
    printed = capsys.readouterr().out
    # a '#' line per other input, the codes' legend, the header, two rows
    assert printed.count("\n") == 4 + sum(1 for n in Design.input_parameters() if n != "kappa")


@pytest.mark.parametrize("argv,message", [
    (["--kappa", "0.3:1.2:3"], "kappa must be in [0.001, 0.999]; got 1.2"),
    (["--kappa", "0.3:0.9"], "argument --kappa: must be START:STOP:N or a comma list; "
                             "got '0.3:0.9'"),
    (["--kappa", "0.3:0.9:0"], "argument --kappa: N of START:STOP:N must be an integer in "
                               "[1, 1000000] (the most designs one sweep evaluates); got '0'"),
    (["--kappa", "0.5,x"], "argument --kappa: must be a number in [0.001, 0.999]; got 'x'"),
    ([], "sweep needs at least one axis, e.g. --kappa 0.3:0.95:66"),
    (["--kappa", "0.5,0.6", "--output", ""], "--output must be a file path; got ''"),
])
def test_vibring_sweep_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    from app.cli import main

    assert main(["sweep", *argv]) == 2
    err = capsys.readouterr().err
    assert err == f"vibring: error: {message}\n"


def test_vibring_sweep_to_netcdf_or_a_clear_message(tmp_path, capsys):
    pytest.importorskip("xarray")
    from app.cli import main

    out = tmp_path / "map.nc"
    code = main(["sweep", "--kappa", "0.5,0.7", "--output", str(out)])
    err = capsys.readouterr().err
    if code == 0:
        import xarray as xr

        ds = xr.open_dataset(out)
        assert ds["peak_ft_db"].dims == ("kappa",)
        assert ds["peak_ft_db"].attrs["units"] == "dB"  # CF attributes survive the file
        assert ds["kappa"].attrs["long_name"] == "stack coupling factor (kappa)"
    else:
        assert code == 2 and err.startswith("vibring: error: writing .nc needs a netCDF "
                                            "engine")
        assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """A real dask.distributed cluster, started as a user would: `dask scheduler` and a
    `dask worker` process with two workers."""
    import os
    import subprocess
    import sys
    import time
    from pathlib import Path

    pytest.importorskip("dask.distributed")
    folder = tmp_path_factory.mktemp("dask")
    file = folder / "scheduler.json"
    dask = str(Path(sys.executable).parent / "dask")
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    scheduler = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                                  "--no-dashboard", "--scheduler-file", str(file)],
                                 cwd=folder, env=env, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    worker = None
    try:
        deadline = time.monotonic() + 60
        while not file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        import json

        time.sleep(0.2)
        address = json.loads(file.read_text())["address"]
        worker = subprocess.Popen([dask, "worker", "--scheduler-file", str(file),
                                   "--nworkers", "2", "--nthreads", "1", "--no-dashboard"],
                                  cwd=folder, env=env, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)
        from dask.distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                proc.terminate()
                try:
                    proc.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    proc.kill()


@pytest.mark.slow
def test_the_scheduler_path_equals_the_local_one(dask_cluster, monkeypatch):
    import vibring_core.design_space as sweep_module

    monkeypatch.setattr(sweep_module, "CHUNK", 500)  # several chunks, on both workers
    design = Design(eta_b=0.01)
    axes = dict(kappa=np.linspace(0.3, 0.95, 40), alpha=np.linspace(0.0, 0.6, 30))
    local = sweep(design, **axes)
    seen = []
    remote = sweep(design, scheduler=dask_cluster, progress=lambda d, n: seen.append(d), **axes)
    assert remote.metrics.keys() == local.metrics.keys()
    for name in local.metrics:
        np.testing.assert_array_equal(remote.metrics[name], local.metrics[name], err_msg=name)
    assert seen[-1] == 1200 and len(seen) == 3
    # another circuit, design by design on the workers
    resonant = Design(capacitance=1.6e-6, shunt="resonant")
    np.testing.assert_array_equal(
        sample(resonant, scheduler=dask_cluster, kappa=[0.5, 0.7]).metrics["peak_ft_db"],
        sample(resonant, kappa=[0.5, 0.7]).metrics["peak_ft_db"])


@pytest.mark.slow
def test_vibring_sweep_on_a_scheduler(dask_cluster, tmp_path, capsys):
    from app.cli import main

    here, there = tmp_path / "here.csv", tmp_path / "there.csv"
    argv = ["sweep", "--kappa", "0.3:0.95:30", "--alpha", "0,0.3,0.6"]
    assert main([*argv, "--output", str(here)]) == 0
    assert main([*argv, "--scheduler", dask_cluster, "--output", str(there)]) == 0
    assert here.read_text() == there.read_text()
    assert main([*argv, "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert capsys.readouterr().err.startswith("vibring: error: scheduler 'tcp://127.0.0.1:9' "
                                              "cannot be reached")


@pytest.mark.slow
def test_peak_frequency_error_is_the_shift_check_quantity(kappa_alpha_map):
    """``peak_ft_frequency_error`` equals the frequency_shift check's value (f_peak/f_n − 1),
    batched and design by design."""
    sw = kappa_alpha_map
    for i, j in [(0, 0), (29, 19), (7, 13)]:
        d = Design(eta_b=0.01, kappa=sw.axes["kappa"][i], alpha=sw.axes["alpha"][j])
        shift = next(c for c in design_checks(d, compute_spectra(d)) if c.id ==
                     "frequency_shift")
        assert sw.metrics[FREQUENCY_ERROR][i, j] == pytest.approx(shift.value, rel=1e-9,
                                                                  abs=1e-12)
    resonant = Design(eta_b=0.01, capacitance=1.6e-6, shunt="resonant")
    one = sample(resonant, kappa=[0.6])
    s = compute_spectra(resonant.copy(kappa=0.6))
    assert one.metrics[FREQUENCY_ERROR][0] == pytest.approx(
        s.summary.peak_ft_frequency_hz / s.derived.f_n_target_hz - 1.0, rel=1e-12)


def test_split_peaks_closer_than_the_samples_are_the_one_design_path_s():
    """Found by hypothesis: a resonant shunt on a nearly uncoupled stack (κ = 0.001) splits the
    mode in two peaks 0.07 % apart, closer than the split search's samples; the batch took
    the lower one (63.0077 against 63.0138 dB): it now starts Newton from the one sampled
    maximum as the one-design path does."""
    design = Design(kappa=0.001, capacitance=1e-12, rated_voltage=0.001, shunt="resonant",
                    alpha=0.0, link_angle=0.1, deflection_ratio=1e-06, beta=0.01, f_nb=1.0,
                    k_b=1.0, eta_b=0.0, f_in=1e-06, f_min=0.001, f_max=1e7, points=2)
    summary = compute_spectra(design).summary
    sw = sample(design, kappa=[0.001])
    assert sw.metrics["peak_ft_db"][0] == pytest.approx(summary.peak_ft_db, rel=1e-12)
    assert sw.metrics["peak_ft_frequency_hz"][0] == pytest.approx(
        summary.peak_ft_frequency_hz, rel=1e-9)
