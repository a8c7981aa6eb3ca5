"""Tolerance Monte Carlo and the optimiser on the batched path."""

import json

import numpy as np
import pytest

from vibring_core import Design, compute_spectra, design_checks, sweep
from vibring_core.optimisation import OBJECTIVES, optimise
from vibring_core.tolerancing import SPREAD_PARAMETERS, tolerance

C = 1.6e-6


@pytest.fixture(scope="module")
def table10_default_with_c():
    """The default Table 10 design (κ 0.7, α 0.2, β 0.8) with C = 1.6 µF."""
    return Design(capacitance=C)


def test_zero_spreads_are_the_deterministic_design(table10_default_with_c):
    d = table10_default_with_c
    r = tolerance(d, {"capacitance": ("normal", 0.0), "kappa": ("uniform", 0.0)}, n=7)
    s = compute_spectra(d)
    for band in r.ft_db_bands:
        np.testing.assert_allclose(band, s.force_transmissibility_db, rtol=1e-12, atol=1e-12)
    for band in r.power_mean_bands:
        np.testing.assert_allclose(band, s.power_mean, rtol=1e-12)
    # grid peaks refined by a parabola: within 1e-4 dB of the exact peak on 2001 points
    assert r.metrics["peak_ft_db"] == pytest.approx(np.full(7, s.summary.peak_ft_db),
                                                    abs=1e-4)
    assert r.yield_checks == 1.0
    checks = design_checks(d, s)
    assert (r.yield_sound == 1.0) == all(c.status in ("pass", "info") for c in checks)


@pytest.mark.slow
def test_bands_are_ordered_and_the_seed_reproduces(table10_default_with_c):
    spreads = {"capacitance": ("normal", 0.05), "kappa": ("uniform", 0.02),
               "k_b": ("normal", 0.1), "eta_b": ("uniform", 0.5), "alpha": ("normal", 0.1)}
    a = tolerance(table10_default_with_c, spreads, n=400, seed=3, target_peak_ft_db=20.0)
    b = tolerance(table10_default_with_c, spreads, n=400, seed=3, target_peak_ft_db=20.0)
    c = tolerance(table10_default_with_c, spreads, n=400, seed=4)
    assert np.all(a.ft_db_bands[0] <= a.ft_db_bands[1]) and np.all(
        a.ft_db_bands[1] <= a.ft_db_bands[2])
    np.testing.assert_array_equal(a.ft_db_bands, b.ft_db_bands)
    assert a.yield_target == b.yield_target and 0.0 < a.yield_target < 1.0
    assert not np.array_equal(a.ft_db_bands, c.ft_db_bands)
    lo, mid, hi = a.percentiles["peak_ft_db"]
    assert lo < mid < hi
    assert np.mean(a.metrics["peak_ft_db"] <= 20.0) >= a.yield_target  # the target's share


@pytest.mark.slow
def test_the_resistor_is_robust_and_the_resonant_shunt_is_not():
    """The same 5 % capacitance spread: the resistive shunt's band is narrower."""
    widths = {}
    for kind in ("resistive", "resonant"):
        d = Design(capacitance=C, shunt=kind, shunt_tuning="optimal", eta_b=0.01)
        r = tolerance(d, {"capacitance": ("normal", 0.05)}, n=500, seed=0)
        lo, _, hi = r.percentiles["peak_ft_db"]
        widths[kind] = hi - lo
        assert np.max(r.ft_db_bands[2] - r.ft_db_bands[0]) > 0.0
    assert widths["resistive"] < widths["resonant"] / 10


def test_tolerance_validation_names_the_problem(table10_default_with_c):
    d = table10_default_with_c
    with pytest.raises(ValueError, match=r"^spreads: beta cannot spread; give one of kappa"):
        tolerance(d, {"beta": ("normal", 0.1)})
    with pytest.raises(ValueError, match=r"^spreads\['kappa'\] kind must be one of normal, "
                                         r"uniform; got 'gauss'$"):
        tolerance(d, {"kappa": ("gauss", 0.1)})
    with pytest.raises(ValueError, match=r"^spreads\['kappa'\] width must be a number in "
                                         r"\[0, inf\); got -1$"):
        tolerance(d, {"kappa": ("normal", -1)})
    with pytest.raises(ValueError, match=r"^spreads\['kappa'\] must be \(kind, width\)"):
        tolerance(d, {"kappa": 0.1})
    with pytest.raises(ValueError, match=r"^spreads\['kappa'\] third item must be "
                                         r"'absolute'; got 'rel'$"):
        tolerance(d, {"kappa": ("normal", 0.1, "rel")})
    with pytest.raises(ValueError, match=r"^spreads: capacitance needs a design that has it"):
        tolerance(Design(), {"capacitance": ("normal", 0.05)})
    with pytest.raises(ValueError, match=r"^spreads: inductance needs a design that has it"):
        tolerance(d, {"inductance": ("normal", 0.05)})
    with pytest.raises(ValueError, match=r"^n must be an integer in \[1, 1000000\]; got 0$"):
        tolerance(d, {}, n=0)
    assert set(SPREAD_PARAMETERS) >= {"kappa", "capacitance", "k_b"}


def _grid_best(design, axes):
    sw = sweep(design, **axes)
    feasible = np.ones(sw.shape, dtype=bool)
    for key, status in sw.metrics.items():
        if key.startswith("status_"):
            feasible &= np.isin(status, (0, 3))
    return np.where(feasible, sw.metrics["peak_ft_db"], np.inf).min()


@pytest.mark.slow
@pytest.mark.parametrize("free", [("kappa", "alpha"), ("kappa", "alpha", "beta")])
def test_optimise_is_never_worse_than_a_brute_force_grid(free):
    d = Design(eta_b=0.01)
    result = optimise(d, free=free, seed=0)
    axes = {name: np.linspace(*Design.param[name].softbounds, 60 if len(free) == 2 else 18)
            for name in free}
    assert result.feasible
    assert result.value <= _grid_best(d, axes) + 0.01
    checks = design_checks(result.design)
    assert all(c.status in ("pass", "info") for c in checks)
    assert result.value == pytest.approx(compute_spectra(result.design).summary.peak_ft_db,
                                         rel=1e-12)
    assert result.binding  # something stops it, and it is named
    again = optimise(d, free=free, seed=0)
    assert again.design.inputs() == result.design.inputs()


@pytest.mark.slow
def test_three_seeds_agree_and_no_finer_grid_finds_better():
    """The issue's case: the default design, κ, α, β free. The former hand-written DE stopped
    at 14.925 dB (κ 0.7247, α 0 on its bound) with seed 0 while seeds 1-2 found 14.864."""
    d = Design()
    values = [optimise(d, seed=seed) for seed in (0, 1, 2)]
    assert all(r.feasible for r in values)
    best = min(r.value for r in values)
    assert max(r.value for r in values) - best <= 0.01
    assert best < 14.87
    axes = {name: np.linspace(*Design.param[name].softbounds, 40)
            for name in ("kappa", "alpha", "beta")}
    assert _grid_best(d, axes) >= best - 0.01


@pytest.mark.slow
def test_optimise_objectives_targets_and_validation():
    d = Design(eta_b=0.01)
    most = optimise(d, free=("kappa",), objective="ft_reduction_db")
    least = optimise(d, free=("kappa",), objective="peak_ft_db")
    assert most.value == pytest.approx(compute_spectra(least.design).summary.ft_reduction_db,
                                       abs=1e-6)
    capped = optimise(d, free=("kappa", "alpha"), objective="peak_power_mean_w",
                      targets={"peak_ft_db": ("max", 20.0)})
    assert compute_spectra(capped.design).summary.peak_ft_db <= 20.0 + 1e-9
    with pytest.raises(ValueError, match=r"^objective must be one of peak_ft_db"):
        optimise(d, objective="mass")
    with pytest.raises(ValueError, match=r"^free: shunt is not a numeric design input$"):
        optimise(d, free=("shunt",))
    with pytest.raises(ValueError, match=r"^bounds\['kappa'\] must lie in"):
        optimise(d, free=("kappa",), bounds={"kappa": (0.5, 1.5)})
    with pytest.raises(ValueError, match=r"^constraints must be 'checks' or None"):
        optimise(d, constraints="all")
    with pytest.raises(ValueError, match=r"^free must name at least one design input$"):
        optimise(d, free=())
    assert "peak_ft_db" in OBJECTIVES


@pytest.mark.slow
def test_vibring_tolerance_and_optimise_print_json_with_their_inputs(capsys):
    import json

    from app.cli import main

    assert main(["tolerance", "--capacitance", "1.6e-6", "--spread",
                 "capacitance=normal:0.05", "--spread", "kappa=uniform:0.02", "--n", "64",
                 "--seed", "2", "--target-peak-ft-db", "20"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["inputs"]["capacitance"] == 1.6e-6 and out["n"] == 64 and out["seed"] == 2
    assert out["spreads"] == {"capacitance": ["normal", 0.05], "kappa": ["uniform", 0.02]}
    direct = tolerance(Design(capacitance=1.6e-6), {"capacitance": ("normal", 0.05),
                                                    "kappa": ("uniform", 0.02)}, n=64, seed=2,
                       target_peak_ft_db=20.0)
    assert out["yield_target"] == direct.yield_target
    assert out["percentiles"]["peak_ft_db"]["p50"] == direct.percentiles["peak_ft_db"][1]
    # The frequency-resolved bands only when asked (issue 28 #12: ~340 kB by default).
    assert "ft_db_bands" not in out and "frequency_hz" not in out
    assert len(json.dumps(out)) < 4000
    assert main(["tolerance", "--capacitance", "1.6e-6", "--spread",
                 "capacitance=normal:0.05", "--spread", "kappa=uniform:0.02", "--n", "64",
                 "--seed", "2", "--bands"]) == 0
    banded = json.loads(capsys.readouterr().out)
    assert len(banded["ft_db_bands"]["p95"]) == len(banded["frequency_hz"]) == 2001
    np.testing.assert_array_equal(banded["power_mean_w_bands"]["p5"], direct.power_mean_bands[0])
    assert banded["percentiles"] == out["percentiles"]
    assert main(["optimise", "--free", "kappa,alpha", "--eta-b", "0.01"]) == 0
    opt = json.loads(capsys.readouterr().out)
    assert opt["feasible"] and opt["free"] == ["kappa", "alpha"]
    assert opt["inputs"]["eta_b"] == 0.01 and opt["design"]["eta_b"] == 0.01
    assert opt["value"] == pytest.approx(compute_spectra(Design(**opt["design"]))
                                         .summary.peak_ft_db, rel=1e-12)


@pytest.mark.parametrize("argv,message", [
    (["tolerance"], "tolerance needs at least one --spread, e.g. --spread "
                    "capacitance=normal:0.05"),
    (["tolerance", "--spread", "kappa=normal"], "argument --spread: must be "
                                                "NAME=KIND:WIDTH[:absolute]; got 'kappa=normal'"),
    # Issue 28 #6: "kappa=normal:5" was taken silently as 500 % (p5-p95 11.6-43.9 dB).
    (["tolerance", "--spread", "kappa=normal:5"], "argument --spread: 'kappa=normal:5': a "
                                                 "relative width of 5 is 500 %; write 5% for "
                                                 "5 %, or 0.05 (a fraction); a relative width "
                                                 "over 1 is refused as ambiguous"),
    (["tolerance", "--spread", "k_b=normal:5%:absolute"], "argument --spread: an absolute "
                                                         "width is in the input's SI unit, "
                                                         "not %; got 'k_b=normal:5%:absolute'"),
    (["tolerance", "--spread", "beta=normal:0.1"], "spreads: beta cannot spread; give one of "
                                                   "kappa, capacitance, k_b, f_nb, eta_b, "
                                                   "alpha, resistance, inductance, "
                                                   "negative_capacitance"),
    (["optimise", "--objective", "mass"], "objective must be one of peak_ft_db, "
                                          "ft_reduction_db, peak_power_mean_w, "
                                          "peak_radial_force_n, peak_stack_voltage_v; got "
                                          "'mass'"),
    (["optimise", "--bound", "kappa=0.5"], "argument --bound: must be NAME=LOW:HIGH; got "
                                           "'kappa=0.5'"),
    (["optimise", "--target", "peak_ft_db=3"], "argument --target: must be METRIC<=VALUE or "
                                               "METRIC>=VALUE; got 'peak_ft_db=3'"),
])
def test_tolerance_and_optimise_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    from app.cli import main

    assert main(argv) == 2
    assert capsys.readouterr().err == f"vibring: error: {message}\n"


def test_a_spread_in_percent_is_the_same_as_its_fraction(capsys):
    from app.cli import main

    runs = []
    for width in ("5%", "0.05"):
        assert main(["tolerance", "--capacitance", "1.6e-6", "--spread",
                     f"capacitance=normal:{width}", "--n", "40"]) == 0
        runs.append(json.loads(capsys.readouterr().out)["percentiles"]["peak_ft_db"])
    assert runs[0] == runs[1]


@pytest.mark.slow
def test_optimise_exits_1_when_nothing_feasible_is_found(capsys):
    from app.cli import main

    # a radial load limit no design meets
    code = main(["optimise", "--free", "kappa", "--radial-load-nominal", "0.001",
                 "--radial-load-max", "0.002"])
    assert code == 1
    import json

    assert json.loads(capsys.readouterr().out)["feasible"] is False
