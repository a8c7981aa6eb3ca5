"""The best design within the free parameters' ranges, every check passing (batched path).

A deterministic differential evolution (Storn & Price 1997, DE/best/1/bin) over the free
inputs, each generation one :func:`~vibring_core.sweep.sample` call (exact metrics and the
checks for the whole population at once), then a Nelder-Mead polish from the best. A design
is feasible when every check passes (``pass`` or ``info``; a warning or a failure is not) and
it meets the optional targets; infeasible designs rank after every feasible one, by how many
checks they miss.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .design import Design, is_choice
from .design_space import STATUS_PREFIX, sample
from .tuning import nelder_mead

#: Objective name → +1 to minimise, −1 to maximise.
OBJECTIVES = {"peak_ft_db": 1.0, "ft_reduction_db": -1.0, "peak_power_mean_w": -1.0,
              "peak_radial_force_n": 1.0, "peak_stack_voltage_v": 1.0}
POPULATION_PER_DIMENSION = 15
GENERATIONS = 60
MUTATION = 0.7
CROSSOVER = 0.9
PASSING = (0, 3)  # pass, info


@dataclass(frozen=True)
class OptimiseResult:
    """The best design found and how it was found.

    Attributes
    ----------
    design : Design
        The optimum (every other input as given).
    objective : str
        The objective's name; ``value`` its value there.
    feasible : bool
        Whether every check passes there (and the targets are met).
    evaluations : int
        Designs evaluated.
    at_bounds : dict
        Free inputs at (within 0.1 % of the range from) a bound: name → ``"low"``/``"high"``.
    binding : tuple of str
        Checks that fail or warn one small step away from the optimum in a direction that
        improves the objective: the constraints that stop it.
    """

    design: Design
    objective: str
    value: float
    feasible: bool
    evaluations: int
    at_bounds: dict
    binding: tuple
    record: dict = field(default_factory=dict, compare=False)


def optimise(design: Design, free=("kappa", "alpha", "beta"), objective: str = "peak_ft_db",
             constraints: str | None = "checks", bounds: dict | None = None, seed: int = 0,
             targets: dict | None = None) -> OptimiseResult:
    """Optimise ``objective`` over the ``free`` inputs of ``design``.

    Parameters
    ----------
    design : Design
        Every other input.
    free : sequence of str
        Numeric design inputs to vary.
    objective : str
        One of :data:`OBJECTIVES` (peak FT and the force and voltage are minimised, the
        reduction and the power maximised).
    constraints : {"checks", None}
        ``"checks"``: every check must pass; ``None``: unconstrained.
    bounds : dict, optional
        Name → (low, high) [SI]; default each input's slider range (its ``softbounds``).
    seed : int
        Seed of the evolution: the same seed, the same result.
    targets : dict, optional
        Metric → (``"max"`` or ``"min"``, value), e.g. ``{"peak_ft_db": ("max", 15.0)}``.

    Raises
    ------
    ValueError
        An unknown objective, input or constraint, or bounds outside an input's range.
    """
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}; got {objective!r}")
    if constraints not in ("checks", None):
        raise ValueError(f"constraints must be 'checks' or None; got {constraints!r}")
    free = tuple(free)
    params = type(design).input_parameters()
    if not free:
        raise ValueError("free must name at least one design input")
    box = []
    for name in free:
        if name not in params or is_choice(params[name]):
            raise ValueError(f"free: {name} is not a numeric design input")
        p = params[name]
        low, high = (bounds or {}).get(name, p.softbounds)
        if not (p.bounds[0] <= low < high <= p.bounds[1]):
            raise ValueError(f"bounds[{name!r}] must lie in {p.bounds} with low < high; got "
                             f"{(low, high)}")
        box.append((float(low), float(high)))
    lo, hi = np.array(box).T
    sense = OBJECTIVES[objective]
    targets = dict(targets or {})
    count = [0]

    def score(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict]:
        """Penalised objective, feasibility and the metrics of a population ``(m, d)``."""
        count[0] += x.shape[0]
        sw = sample(design, **{name: x[:, i] for i, name in enumerate(free)})
        m = sw.metrics
        value = sense * m[objective]
        missed = np.zeros(x.shape[0])
        if constraints == "checks":
            for key, status in m.items():
                if key.startswith(STATUS_PREFIX):
                    missed += ~np.isin(status, PASSING)
        for name, (kind, limit) in targets.items():
            missed += (m[name] > limit) if kind == "max" else (m[name] < limit)
        value = np.where(np.isfinite(value), value, np.inf)
        m = {**m, "_raw": value}
        return value + 1e6 * missed, missed == 0, m

    rng = np.random.default_rng(seed)
    dims = len(free)
    size = POPULATION_PER_DIMENSION * dims
    pop = lo + (hi - lo) * rng.random((size, dims))
    fit, ok, _ = score(pop)
    for _ in range(GENERATIONS):
        best = pop[np.argmin(fit)]
        r1, r2 = (rng.integers(0, size, size) for _ in range(2))
        mutant = np.clip(best + MUTATION * (pop[r1] - pop[r2]), lo, hi)
        cross = rng.random((size, dims)) < CROSSOVER
        cross[np.arange(size), rng.integers(0, dims, size)] = True
        trial = np.where(cross, mutant, pop)
        trial_fit, trial_ok, _ = score(trial)
        better = trial_fit <= fit
        pop[better], fit[better], ok[better] = trial[better], trial_fit[better], trial_ok[better]
        if np.ptp(fit) < 1e-9 * max(1.0, abs(float(np.min(fit)))):
            break
    x0 = pop[np.argmin(fit)]
    # Polish in the unit box (clipped), on the same penalised objective.
    span = hi - lo

    def one(u):
        x = np.clip(lo + span * np.asarray(u), lo, hi)
        return float(score(x[None, :])[0][0])

    u, _, _ = nelder_mead(one, (x0 - lo) / span, step=0.02, max_evaluations=400,
                          x_tolerance=1e-9, f_tolerance=1e-10)
    x_best = np.clip(lo + span * u, lo, hi)
    if one((x_best - lo) / span) > float(np.min(fit)):
        x_best = x0
    fit_best, ok_best, m_best = score(x_best[None, :])
    values = {name: float(x_best[i]) for i, name in enumerate(free)}
    result_design = design.copy(**values)
    at_bounds = {}
    for i, name in enumerate(free):
        if x_best[i] - lo[i] <= 1e-3 * span[i]:
            at_bounds[name] = "low"
        elif hi[i] - x_best[i] <= 1e-3 * span[i]:
            at_bounds[name] = "high"
    binding = _binding(score, x_best, lo, hi, free, sense * m_best[objective][0])
    return OptimiseResult(result_design, objective, float(m_best[objective][0]),
                          bool(ok_best[0]), count[0], at_bounds, binding,
                          {"free": free, "bounds": dict(zip(free, box)), "seed": seed,
                           "constraints": constraints, "targets": targets})


def _binding(score, x, lo, hi, free, best) -> tuple:
    """Checks that fail or warn one step (1 % of the range) away from ``x`` where the
    objective (``best`` there, minimised) would improve."""
    steps = []
    for i in range(len(free)):
        for sign in (-1.0, 1.0):
            y = x.copy()
            y[i] = min(max(y[i] + sign * 0.01 * (hi[i] - lo[i]), lo[i]), hi[i])
            steps.append(y)
    _, ok, m = score(np.array(steps))
    names = set()
    for k in range(len(steps)):
        if not ok[k] and m["_raw"][k] < best:
            for key, status in m.items():
                if key.startswith(STATUS_PREFIX) and status[k] not in PASSING:
                    names.add(key[len(STATUS_PREFIX):])
    return tuple(sorted(names))
