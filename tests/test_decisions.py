"""Decisions under uncertainty: the damping-power front, the robust optimum, Sobol indices."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from vibring_core import Design, design_checks, sample
from vibring_core.front import front, non_dominated

ROOT = Path(__file__).resolve().parent.parent
#: Sec. 4.2's lesson 3 trade-off, on a stack that can be built (C, k_sc and 0.1 mm layers
#: agree: realisable_stack passes), κ ±2 %, C ±5 %.
LESSON3_DESIGN = dict(capacitance=6.5e-7)
TOLERANCES = {"kappa": ("normal", 0.02), "capacitance": ("normal", 0.05)}


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(1, 60), st.integers(2, 3)),
              elements=st.floats(-5, 5, allow_nan=False).map(lambda x: round(x, 1))))
def test_the_filter_keeps_exactly_the_non_dominated_rows(values):
    kept = set(non_dominated(values).tolist())

    def dominates(a, b):
        return bool(np.all(a <= b) and np.any(a < b))

    for i, row in enumerate(values):
        beaten = any(dominates(values[j], row) for j in range(len(values)))
        if i in kept:
            assert not beaten
        elif not beaten:  # a duplicate of a kept row
            assert any(np.array_equal(values[j], row) for j in kept)
    assert len({tuple(values[i]) for i in kept}) == len(kept)


@pytest.fixture(scope="module")
def lesson3_front():
    """The peak-FT / mean-power front over κ, α, β (Sec. 4.2, lessons 1 and 3)."""
    return front(Design(**LESSON3_DESIGN), n=4096)


@pytest.mark.slow
def test_the_front_is_many_designs_each_passing_every_check(lesson3_front):
    fr = lesson3_front
    assert len(fr) >= 100 and fr.feasible <= fr.evaluations
    ft, power = fr.values["peak_ft_db"], fr.values["peak_power_mean_w"]
    assert np.all(np.diff(ft) >= 0) and np.all(np.diff(power) > 0)  # a trade-off
    for i in np.linspace(0, len(fr) - 1, 6).astype(int):
        d = fr.design(i)
        assert all(c.status in ("pass", "info") for c in design_checks(d))


@pytest.mark.slow
def test_no_grid_design_beats_the_front_by_more_than_the_target(lesson3_front):
    """A 20×20×20 grid (coarser than the benchmark's 40³, for speed): at equal or more power,
    no feasible grid design has a peak FT 0.05 dB below the front's."""
    fr = lesson3_front
    d = Design(**LESSON3_DESIGN)
    axes = [np.linspace(*Design.param[n].softbounds, 20) for n in fr.free]
    grid = np.meshgrid(*axes, indexing="ij")
    sw = sample(d, **{n: g.ravel() for n, g in zip(fr.free, grid)})
    ok = np.ones(grid[0].size, dtype=bool)
    for key, status in sw.metrics.items():
        if key.startswith("status_"):
            ok &= np.isin(status, (0, 3))
    g_ft, g_p = sw.metrics["peak_ft_db"][ok], sw.metrics["peak_power_mean_w"][ok]
    ft, power = fr.values["peak_ft_db"], fr.values["peak_power_mean_w"]
    for f_i, p_i in zip(ft, power):
        better = g_ft[g_p >= p_i]
        assert better.size == 0 or better.min() >= f_i - 0.05


def test_a_front_refuses_what_it_cannot_do():
    with pytest.raises(ValueError, match=r"^objectives: 'mass' is not one of peak_ft_db"):
        front(Design(), objectives=("peak_ft_db", "mass"))
    with pytest.raises(ValueError, match=r"^objectives must name two or three"):
        front(Design(), objectives=("peak_ft_db",))
    with pytest.raises(ValueError, match=r"^free: shunt is not a numeric design input$"):
        front(Design(), free=("shunt",))
    with pytest.raises(ValueError, match=r"^n must be an integer in \[64, 1000000\]; got 10"):
        front(Design(), n=10)


@pytest.mark.slow
def test_the_robust_optimum_survives_its_tolerances():
    """The issue's target: with κ ±2 % and C ±5 %, 500 builds a candidate, the robust
    optimum's yield is at least the nominal optimum's + 0.5; the same seed, the same optimum
    (common random numbers)."""
    from vibring_core.optima import side_by_side
    from vibring_core.robust import optimise_robust

    d = Design(**LESSON3_DESIGN)
    both = side_by_side(d, TOLERANCES, builds=500)
    nominal, robust = both["nominal"], both["robust_optimum"]
    assert robust["yield_sound"] >= nominal["yield_sound"] + 0.5
    assert robust["value"] > nominal["value"]  # robustness costs some nominal peak FT
    # The margins side by side: the nominal optimum sits on the frequency-shift limit.
    shift = {c["id"]: c for c in nominal["checks"]}["frequency_shift"]
    assert abs(abs(shift["value"]) - shift["limit"]) < 1e-3 * shift["limit"]
    assert {c["id"] for c in robust["checks"]} == {c["id"] for c in nominal["checks"]}
    again = optimise_robust(d, TOLERANCES, builds=500)
    assert again.yield_sound == robust["yield_sound"]
    assert {n: getattr(again.design, n) for n in ("kappa", "alpha", "beta")} == \
        robust["inputs"]


def test_the_robust_search_refuses_what_it_cannot_do():
    from vibring_core.robust import optimise_robust

    d = Design(**LESSON3_DESIGN)
    with pytest.raises(ValueError, match=r"^robust must be one of 'yield', 'p95'"):
        optimise_robust(d, TOLERANCES, robust="mean")
    with pytest.raises(ValueError, match=r"^a robust search needs spreads"):
        optimise_robust(d, {})
    with pytest.raises(ValueError, match=r"^builds must be an integer in \[50, 20000\]"):
        optimise_robust(d, TOLERANCES, builds=10)
    with pytest.raises(ValueError, match=r"spreads: mass cannot spread"):
        optimise_robust(d, {"mass": ("normal", 0.1)})
    from vibring_core import optimise

    with pytest.raises(ValueError, match=r"^spreads: give robust='yield' or robust='p95'"):
        optimise(d, spreads=TOLERANCES)
    with pytest.raises(ValueError, match=r"^robust: the builds' checks are the constraint"):
        optimise(d, spreads=TOLERANCES, robust="yield", targets={"peak_ft_db": ("max", 20)})


def test_sobol_indices_of_an_additive_function_are_its_shares():
    """f = Σ a_i x_i with x_i uniform on [0, 1]: S1_i = ST_i = a_i²/Σa², summing to 1."""
    pytest.importorskip("SALib")
    from vibring_core.global_sensitivity import sobol_of

    a = np.array([1.0, 2.0, 3.0, 0.5, 0.2, 1.5, 0.8, 0.1])
    problem = {"num_vars": 8, "names": [f"x{i}" for i in range(8)], "bounds": [[0, 1]] * 8}
    result = sobol_of(lambda x: x @ a, problem, n=1024)["y"]
    s1 = np.array([result[n]["S1"] for n in problem["names"]])
    st_ = np.array([result[n]["ST"] for n in problem["names"]])
    assert abs(s1.sum() - 1.0) <= 0.05
    np.testing.assert_allclose(s1, a**2 / np.sum(a**2), atol=0.03)
    np.testing.assert_allclose(st_, a**2 / np.sum(a**2), atol=0.03)


def test_sobol_indices_say_which_tolerance_to_tighten():
    pytest.importorskip("SALib")
    from vibring_core.global_sensitivity import sobol_indices

    d = Design(capacitance=6.5e-7, shunt="resonant")
    r = sobol_indices(d, {**TOLERANCES, "k_b": ("normal", 0.05)}, n=256)
    assert r.builds == 256 * 5
    peak = r.indices["peak_ft_db"]
    assert set(peak) == {"kappa", "capacitance", "k_b"}
    top = max(peak, key=lambda n: peak[n]["S1"])
    assert f"comes from {top} alone" in r.sentence()
    assert all(v["ST"] >= v["S1"] - 3 * v["ST_conf"] for v in peak.values())


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "app", *args], capture_output=True,
                          text=True, timeout=300, cwd=ROOT)


@pytest.mark.slow
def test_the_front_and_sobol_from_the_command_line(tmp_path):
    out = tmp_path / "front.csv"
    run = _cli("front", "--capacitance", "6.5e-7", "--n", "1024", "--objectives",
               "peak_ft_db,peak_power_mean_w", "--output", str(out))
    assert run.returncode == 0, run.stderr
    lines = out.read_text().splitlines()
    head = [ln for ln in lines if ln.startswith("#")]
    assert "resistance" not in "".join(head)  # not a value this design uses
    assert lines[len(head)] == "kappa,alpha,beta,peak_ft_db,peak_power_mean_w"
    assert len(lines) - len(head) - 1 >= 50
    bad = _cli("front", "--objectives", "peak_ft_db")
    assert bad.returncode == 2 and bad.stderr.startswith("vibring: error: objectives must")
    if __import__("importlib").util.find_spec("SALib") is None:
        return
    run = _cli("sobol", "--capacitance", "6.5e-7", "--spread", "kappa=normal:0.02",
               "--spread", "capacitance=normal:0.05", "--n", "128")
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout)
    assert set(result["indices"]["peak_ft_db"]) == {"kappa", "capacitance"}
    assert "variance comes from" in result["sentences"]["peak_ft_db"]
    bad = _cli("sobol", "--spread", "kappa=normal:0.02", "--n", "100")
    assert bad.returncode == 2 and "n must be a power of two" in bad.stderr
    bad = _cli("optimise", "--spread", "kappa=normal:0.02")
    assert bad.returncode == 2 and "give --robust yield or --robust p95" in bad.stderr
