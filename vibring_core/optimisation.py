"""The best design within the free parameters' ranges, every check passing (batched path).

scipy's differential evolution (:func:`scipy.optimize.differential_evolution`, vectorised,
seeded: the same seed, the same result) over the free inputs in the unit box, each generation
one :func:`~vibring_core.design_space.sample` call (exact metrics and the checks for the whole
population at once), then scipy's Nelder-Mead polish from the best. A design
is feasible when every check passes (``pass`` or ``info``; a warning or a failure is not) and
it meets the optional targets; infeasible designs rank after every feasible one, by how many
checks they miss.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import differential_evolution, minimize

from .design import Design
from .design_space import STATUS_PREFIX, free_box, sample

#: Objective name → +1 to minimise, −1 to maximise.
OBJECTIVES = {"peak_ft_db": 1.0, "ft_reduction_db": -1.0, "peak_power_mean_w": -1.0,
              "peak_radial_force_n": 1.0, "peak_stack_voltage_v": 1.0}
#: scipy's ``popsize`` (members per free input), generations, mutation dither range and
#: crossover probability (scipy's defaults but a larger mutation floor: the feasible region
#: is a thin shell along the checks' edges).
POPULATION_PER_DIMENSION = 15
GENERATIONS = 100
MUTATION = (0.5, 1.0)
CROSSOVER = 0.9
#: The Nelder-Mead polish: its first simplex's step in the unit box, and its evaluations.
POLISH_STEP = 0.02
POLISH_EVALUATIONS = 400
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


def optimise(design: Design, free=Design.optimiser_free(), objective: str = "peak_ft_db",
             constraints: str | None = "checks", bounds: dict | None = None, seed: int = 0,
             targets: dict | None = None, spreads: dict | None = None,
             robust: str | None = None, builds: int = 500):
    """Optimise ``objective`` over the ``free`` inputs of ``design``.

    With ``robust`` (``"yield"`` or ``"p95"``) and ``spreads``, the builds under the spreads
    are optimised instead (:func:`~vibring_core.robust.optimise_robust`, ``builds`` a
    candidate, common random numbers) and a :class:`~vibring_core.robust.RobustResult` is
    returned; ``constraints`` and ``targets`` do not apply (the builds' checks are the
    constraint).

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
    if robust is not None or spreads:
        if robust is None:
            raise ValueError("spreads: give robust='yield' or robust='p95' too")
        if targets or constraints != "checks":
            raise ValueError("robust: the builds' checks are the constraint; leave out targets "
                             "and constraints")
        from .robust import optimise_robust

        return optimise_robust(design, spreads or {}, free=free, objective=objective,
                               robust=robust, builds=builds, bounds=bounds, seed=seed)
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}; got {objective!r}")
    if constraints not in ("checks", None):
        raise ValueError(f"constraints must be 'checks' or None; got {constraints!r}")
    free = tuple(free)
    if not free:
        raise ValueError("free must name at least one design input")
    box = free_box(design, free, bounds)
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

    span = hi - lo
    dims = len(free)

    def population(u: np.ndarray) -> np.ndarray:
        """scipy's vectorised call: ``u`` of shape ``(d, S)`` in the unit box → ``(S,)``."""
        x = np.clip(lo[:, None] + span[:, None] * np.asarray(u).reshape(dims, -1), lo[:, None],
                    hi[:, None])
        return score(x.T)[0]

    def one(u) -> float:
        return float(population(np.asarray(u)[:, None])[0])

    # scipy's differential evolution over the unit box, the whole population in one batched
    # call a generation; several seeds of it agree within 0.01 dB where the former
    # hand-written DE/best/1 stopped 0.06 dB short on a constraint's edge.
    found = differential_evolution(
        population, [(0.0, 1.0)] * dims, popsize=POPULATION_PER_DIMENSION,
        maxiter=GENERATIONS, mutation=MUTATION, recombination=CROSSOVER, tol=1e-10,
        atol=0.0, seed=seed, polish=False, init="sobol", vectorized=True,
        updating="deferred")
    # Polish: Nelder-Mead (the penalised objective steps at each check's edge, so no
    # gradient method) from the best, in the unit box.
    simplex = np.clip(found.x + np.vstack([np.zeros(dims), POLISH_STEP * np.eye(dims)]), 0.0,
                      1.0)
    polished = minimize(one, found.x, method="Nelder-Mead", bounds=[(0.0, 1.0)] * dims,
                        options=dict(initial_simplex=simplex, xatol=1e-9, fatol=1e-10,
                                     maxfev=POLISH_EVALUATIONS))
    u_best = polished.x if polished.fun <= found.fun else found.x
    x_best = np.clip(lo + span * u_best, lo, hi)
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
