"""vibring benchmark: decisions under uncertainty (the front, the robust optimum, Sobol).

    python benchmarks/decisions.py [--output benchmarks/decisions.json]

Side by side in one run, on a stack that can be built (C 0.65 µF with the default 0.1 mm
layers, 25 mm², 15.8 mm: realisable_stack passes), κ ±2 %, C ±5 %:

- the peak-FT / mean-power front over κ, α, β: ``vibring_core.front`` (a dense batched Sobol
  sample, filtered exactly, three rounds around the front) against a brute-force 40×40×40
  grid's front (its worst shortfall: dB at equal or more power, and power at equal or less
  dB), and against pymoo's NSGA-II (where installed) given the same time: which front is the
  better per second;
- the robust optimum (500 builds a candidate) against the nominal one: yields, time;
- Sobol indices for 8 spread inputs (a resonant design), N = 1024.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vibring_core import Design, sample  # noqa: E402
from vibring_core.front import non_dominated, front  # noqa: E402

FREE = ("kappa", "alpha", "beta")
TOLERANCES = {"kappa": ("normal", 0.02), "capacitance": ("normal", 0.05)}


def _feasible(metrics) -> np.ndarray:
    ok = np.ones(len(metrics["peak_ft_db"]), dtype=bool)
    for key, status in metrics.items():
        if key.startswith("status_"):
            ok &= np.isin(status, (0, 3))
    return ok


def shortfall(ft, power, ref_ft, ref_power) -> dict:
    """How far the reference front beats (ft, power) at its worst: dB at equal or more power,
    and relative power at equal or less dB."""
    db, rel = 0.0, 0.0
    for f_i, p_i in zip(ft, power):
        more = ref_ft[ref_power >= p_i]
        if more.size:
            db = max(db, f_i - more.min())
        less = ref_power[ref_ft <= f_i]
        if less.size:
            rel = max(rel, less.max() / p_i - 1.0)
    return {"db": float(db), "power_fraction": float(rel)}


def grid_front(design: Design, points: int = 40) -> tuple[np.ndarray, np.ndarray, float]:
    start = time.perf_counter()
    axes = [np.linspace(*Design.param[n].softbounds, points) for n in FREE]
    grid = np.meshgrid(*axes, indexing="ij")
    sw = sample(design, **{n: g.ravel() for n, g in zip(FREE, grid)})
    ok = _feasible(sw.metrics)
    v = np.column_stack([sw.metrics["peak_ft_db"], -sw.metrics["peak_power_mean_w"]])[ok]
    best = non_dominated(v)
    return v[best, 0], -v[best, 1], time.perf_counter() - start


def nsga2_front(design: Design, seconds: float) -> dict | None:
    """pymoo's NSGA-II over the same box, the checks as one constraint, for about
    ``seconds``; None without pymoo."""
    try:
        from pymoo.algorithms.moo.nsga2 import NSGA2
        from pymoo.core.problem import Problem
        from pymoo.optimize import minimize
        from pymoo.termination.max_time import TimeBasedTermination
    except ImportError:
        return None
    lo = np.array([Design.param[n].softbounds[0] for n in FREE])
    hi = np.array([Design.param[n].softbounds[1] for n in FREE])

    class Ring(Problem):
        def __init__(self):
            super().__init__(n_var=3, n_obj=2, n_ieq_constr=1, xl=lo, xu=hi)

        def _evaluate(self, x, out, *args, **kwargs):
            sw = sample(design, **{n: x[:, i] for i, n in enumerate(FREE)})
            out["F"] = np.column_stack([sw.metrics["peak_ft_db"],
                                        -sw.metrics["peak_power_mean_w"]])
            out["G"] = np.where(_feasible(sw.metrics), -1.0, 1.0)[:, None]

    start = time.perf_counter()
    res = minimize(Ring(), NSGA2(pop_size=200), TimeBasedTermination(seconds), seed=1,
                   verbose=False)
    wall = time.perf_counter() - start
    f = np.atleast_2d(res.F) if res.F is not None else np.zeros((0, 2))
    return {"s": wall, "designs": int(len(f)), "ft": f[:, 0], "power": -f[:, 1],
            "evaluations": int(res.algorithm.evaluator.n_eval)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--output", default=None)
    args = ap.parse_args()
    design = Design(capacitance=6.5e-7)
    out: dict = {}
    start = time.perf_counter()
    fr = front(design)
    out["front_s"] = time.perf_counter() - start
    out["front_designs"] = len(fr)
    out["front_evaluations"] = fr.evaluations
    g_ft, g_p, g_s = grid_front(design)
    out["grid_40_cubed_s"] = g_s
    out["grid_front_designs"] = int(g_ft.size)
    ft, power = fr.values["peak_ft_db"], fr.values["peak_power_mean_w"]
    out["front_shortfall_vs_grid"] = shortfall(ft, power, g_ft, g_p)
    out["grid_shortfall_vs_front"] = shortfall(g_ft, g_p, ft, power)
    nsga = nsga2_front(design, out["front_s"])
    if nsga is not None:
        out["nsga2_same_time"] = {
            "s": nsga["s"], "designs": nsga["designs"], "evaluations": nsga["evaluations"],
            "shortfall_vs_grid": shortfall(nsga["ft"], nsga["power"], g_ft, g_p),
            "front_shortfall_vs_nsga2": shortfall(ft, power, nsga["ft"], nsga["power"]),
            "nsga2_shortfall_vs_front": shortfall(nsga["ft"], nsga["power"], ft, power)}
    from vibring_core.optima import side_by_side

    start = time.perf_counter()
    both = side_by_side(design, TOLERANCES, builds=500)
    out["robust_and_nominal_s"] = time.perf_counter() - start
    out["robust"] = {k: both["robust_optimum"][k] for k in ("inputs", "value", "yield_sound",
                                                           "percentiles")}
    out["nominal"] = {k: both["nominal"][k] for k in ("inputs", "value", "yield_sound",
                                                     "percentiles", "binding")}
    out["robust_evaluations"] = both["evaluations"]["robust"]
    from vibring_core.robust import optimise_robust

    start = time.perf_counter()
    optimise_robust(design, TOLERANCES, builds=500)
    out["robust_alone_s"] = time.perf_counter() - start
    try:
        from vibring_core.global_sensitivity import sobol_indices

        spreads = {**TOLERANCES, "k_b": ("normal", 0.05), "f_nb": ("normal", 0.02),
                   "eta_b": ("uniform", 0.3), "alpha": ("normal", 0.05),
                   "resistance": ("normal", 0.01), "inductance": ("normal", 0.02)}
        resonant = Design(capacitance=6.5e-7, shunt="resonant")
        start = time.perf_counter()
        r = sobol_indices(resonant, spreads, n=1024)
        out["sobol_8_inputs_n1024_s"] = time.perf_counter() - start
        out["sobol_builds"] = r.builds
        out["sobol_sentence"] = r.sentence()
    except ImportError:
        out["sobol_8_inputs_n1024_s"] = None
    text = json.dumps(out, indent=2)
    print(text)
    if args.output:
        Path(args.output).write_text(text + "\n")


if __name__ == "__main__":
    main()
