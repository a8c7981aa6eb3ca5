"""The trade-off front: designs no other design beats on two or three objectives at once.

The report's lessons are trade-offs (Sec. 4.2: a ring stiffer than the driveline yet with the
highest loss factor; "as the resonant response is suppressed less power will be generated").
:func:`front` gives the whole trade-off over the free inputs, every check passing.

Method: an exact non-dominated filter over a dense batched sample (scrambled Sobol points,
:class:`scipy.stats.qmc.Sobol`, evaluated by :func:`~vibring_core.design_space.sample`, the
batched path: ~5 µs a design) with the box's edges, then rounds that sample again around the
front's points, finer each round, and filter again. Measured against pymoo's NSGA-II
(``benchmarks/decisions.py``, population 200, given the same 0.6 s): neither front is beaten
by a brute-force 40×40×40 grid's, each beats the other somewhere by at most 0.06 dB, and the
dense filter gives 1122 designs to NSGA-II's 200, with no dependency; so it is the method. The
filter is hand-written (a sort and a running minimum for two objectives, a chunked vectorised
dominance test for three) because it is a dozen lines of numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .design import Design
from .design_space import FREQUENCY_ERROR, STATUS_PREFIX, free_box, sample

#: Objective → (sense: +1 minimised, −1 maximised; unit; meaning).
FRONT_OBJECTIVES = {
    "peak_ft_db": (1.0, "dB", "peak force transmissibility (least)"),
    "ft_reduction_db": (-1.0, "dB", "reduction against the baseline (largest)"),
    "peak_power_mean_w": (-1.0, "W", "peak mean shunt power (most)"),
    "frequency_shift": (1.0, "-", "|FT peak − target β·f_n,b| / target (least)"),
}
PASSING = (0, 3)  # pass, info
#: Refinement: rounds, new points a round (a share of the first sample), their step in the
#: unit box (a normal's standard deviation).
REFINE_ROUNDS = 3
REFINE_SHARE = 0.5
REFINE_STEP = 0.02
#: Points a free input of the edge grid evaluated with the first sample.
EDGE_POINTS = 6


def non_dominated(values: np.ndarray) -> np.ndarray:
    """Indices of the rows of ``values`` (``(n, k)``, every column minimised) that no other
    row dominates (as good in every column and better in one); exact, ties kept once.

    Two columns: a sort on the first and a running minimum of the second. More: a
    dominance test of each candidate against the others, vectorised in chunks."""
    v = np.asarray(values, dtype=float)
    n, k = v.shape
    if n == 0:
        return np.zeros(0, dtype=int)
    order = np.lexsort(tuple(v[:, j] for j in reversed(range(k))))
    v_sorted = v[order]
    if k == 2:
        best = np.minimum.accumulate(v_sorted[:, 1])
        keep = np.r_[True, v_sorted[1:, 1] < best[:-1]]
        return order[keep]
    keep = np.ones(n, dtype=bool)
    chunk = max(1, 2_000_000 // max(n, 1))
    for start in range(0, n, chunk):
        block = v_sorted[start:start + chunk]
        le = (v_sorted[None, :, :] <= block[:, None, :]).all(axis=2)
        lt = (v_sorted[None, :, :] < block[:, None, :]).any(axis=2)
        dominated = (le & lt).any(axis=1)
        keep[start:start + chunk] = ~dominated
    # exact duplicates: keep the first of each
    kept = order[keep]
    _, first = np.unique(v[kept], axis=0, return_index=True)
    return kept[np.sort(first)]


@dataclass(frozen=True)
class Front:
    """The front (:func:`front`), sorted by the first objective.

    Attributes
    ----------
    free : tuple of str
    objectives : tuple of str
    inputs : dict of ndarray
        Each free input's value on the front [SI].
    values : dict of ndarray
        Each objective's value on the front (its own sense: dB, W, a ratio).
    evaluations : int
        Designs evaluated.
    feasible : int
        Of them, designs passing every check.
    base : dict
        Every other input.
    """

    free: tuple
    objectives: tuple
    inputs: dict
    values: dict
    evaluations: int
    feasible: int
    base: dict

    def __len__(self) -> int:
        return len(next(iter(self.values.values())))

    def design(self, i: int, design_class=Design) -> Design:
        """The front's ``i``-th design."""
        return design_class(**{**self.base, **{n: float(v[i]) for n, v in
                                               self.inputs.items()}})

    def columns(self) -> dict:
        return {**self.inputs, **self.values}

    def to_csv(self, fh) -> None:
        """One row per front design: the free inputs, then the objectives (SI); ``#`` lines
        name the other inputs, the objectives' senses and the counts."""
        fh.write(f"# front over {', '.join(self.free)}: {len(self)} designs no other beats "
                 f"on {', '.join(self.objectives)} (every check passing); "
                 f"{self.evaluations} evaluated, {self.feasible} feasible\n")
        for name in self.objectives:
            sense, unit, meaning = FRONT_OBJECTIVES[name]
            fh.write(f"# {name} [{unit}]: {meaning}\n")
        for name, value in self.base.items():
            if name not in self.inputs and value is not None:  # a value it uses
                fh.write(f"# {name} = {value}\n")
        cols = self.columns()
        fh.write(",".join(cols) + "\n")
        for row in zip(*cols.values()):
            fh.write(",".join(repr(float(x)) for x in row) + "\n")


def _objective_values(metrics: dict, name: str) -> np.ndarray:
    if name == "frequency_shift":
        return np.abs(metrics[FREQUENCY_ERROR])
    return np.asarray(metrics[name], dtype=float)


def front(design: Design, free=Design.optimiser_free(),
          objectives=("peak_ft_db", "peak_power_mean_w"), n: int = 8192,
          bounds: dict | None = None, seed: int = 0, refine: int = REFINE_ROUNDS) -> Front:
    """The designs over ``free`` that no other beats on every one of ``objectives`` at once,
    every check passing (module docstring for the method).

    Parameters
    ----------
    design : Design
        Every other input.
    free : sequence of str
        Numeric design inputs to vary (1 to 6).
    objectives : sequence of str
        Two or three of :data:`FRONT_OBJECTIVES`.
    n : int
        Sobol points of the first sample, in [64, 1 000 000] (a power of two is best).
    bounds : dict, optional
        Name → (low, high) [SI]; default each input's slider range.
    seed : int
        Scrambling seed of the Sobol points: the same seed, the same front.
    refine : int
        Rounds of sampling again around the front (0: the first sample's front).

    Raises
    ------
    ValueError
        An unknown objective or input, a bad count or bounds.
    """
    from scipy.stats import qmc

    objectives = tuple(dict.fromkeys(objectives))
    unknown = [o for o in objectives if o not in FRONT_OBJECTIVES]
    if unknown:
        raise ValueError(f"objectives: {unknown[0]!r} is not one of "
                         f"{', '.join(FRONT_OBJECTIVES)}")
    if not 2 <= len(objectives) <= 3:
        raise ValueError(f"objectives must name two or three of {', '.join(FRONT_OBJECTIVES)};"
                         f" got {len(objectives)}")
    if (isinstance(n, bool) or not isinstance(n, (int, np.integer))
            or not 64 <= n <= 1_000_000):
        raise ValueError(f"n must be an integer in [64, 1000000]; got {n!r}")
    free = tuple(dict.fromkeys(free))
    if not 1 <= len(free) <= 6:
        raise ValueError(f"free must name 1 to 6 numeric design inputs; got {len(free)}")
    box = free_box(design, free, bounds)
    lo, hi = np.array(box).T
    senses = np.array([FRONT_OBJECTIVES[o][0] for o in objectives])
    rng = np.random.default_rng(seed)
    sobol = qmc.Sobol(len(free), scramble=True, seed=seed)
    m = 2 ** int(math.ceil(math.log2(n)))
    units = sobol.random_base2(int(math.log2(m)))[:n]
    evaluated = {"u": [], "v": [], "ok": []}

    def evaluate(u: np.ndarray) -> None:
        x = lo + (hi - lo) * np.clip(u, 0.0, 1.0)
        sw = sample(design, **{name: x[:, i] for i, name in enumerate(free)})
        ok = np.ones(len(x), dtype=bool)
        for key, status in sw.metrics.items():
            if key.startswith(STATUS_PREFIX):
                ok &= np.isin(status, PASSING)
        v = np.column_stack([_objective_values(sw.metrics, o) for o in objectives])
        ok &= np.isfinite(v).all(axis=1)
        evaluated["u"].append(np.clip(u, 0.0, 1.0))
        evaluated["v"].append(v)
        evaluated["ok"].append(ok)

    # The box's edges too (a 6-point grid a free input, corners included): the front's
    # ends often lie on a bound, where scrambled points seldom land.
    edges = np.stack(np.meshgrid(*[np.linspace(0.0, 1.0, EDGE_POINTS)] * len(free),
                                 indexing="ij"), axis=-1).reshape(-1, len(free))
    evaluate(np.vstack([units, edges]))
    for round_ in range(max(0, int(refine))):
        u_all, v_all, ok_all = (np.concatenate(evaluated[k]) for k in ("u", "v", "ok"))
        idx = np.flatnonzero(ok_all)
        if idx.size == 0:
            break
        best = idx[non_dominated(v_all[idx] * senses)]
        count = max(int(REFINE_SHARE * n), 1)
        parents = u_all[best][rng.integers(0, best.size, count)]
        step = REFINE_STEP / 2 ** round_  # finer each round
        evaluate(parents + step * rng.standard_normal(parents.shape))
    u_all, v_all, ok_all = (np.concatenate(evaluated[k]) for k in ("u", "v", "ok"))
    idx = np.flatnonzero(ok_all)
    best = idx[non_dominated(v_all[idx] * senses)] if idx.size else idx
    best = best[np.argsort(v_all[best, 0] * senses[0], kind="stable")]
    x = lo + (hi - lo) * u_all[best]
    base = {k: v for k, v in design.inputs().items() if k not in free}
    return Front(free=free, objectives=objectives,
                 inputs={name: x[:, i] for i, name in enumerate(free)},
                 values={o: v_all[best, j] for j, o in enumerate(objectives)},
                 evaluations=int(u_all.shape[0]), feasible=int(idx.size), base=base)
