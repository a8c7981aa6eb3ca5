"""Designs that survive their tolerances: the robust optimum.

The nominal optimum (:func:`~vibring_core.optimise`) sits on the checks' edges: built with
κ ±2 % and C ±5 %, most of its units warn. :func:`optimise_robust` searches the same free inputs
for the design whose *builds* do best under the tolerance spreads (:func:`~vibring_core.
tolerance`, the ring as built, its circuit fixed as built):

- ``robust="yield"``: the largest share of builds that pass every check without a warning (the
  yield as docs/explorer.md defines it), ties broken by the builds' median objective;
- ``robust="p95"``: the best 95th percentile of the objective over the builds (its worse
  side: the 95th of a peak FT, the 5th of a power), a build that does not pass every check
  counting as the worst, so the value is finite only where ≥ 95 % of the builds are sound.

Common random numbers: every candidate's builds use the same draws (the tolerance's per-input
streams of one seed), so two candidates differ by their design, not by their dice, and the
search does not chase noise. Each candidate's builds are evaluated on a local grid around its
resonance (:func:`local_grid`: 401 points, 0.3 % apart) rather than the design's 2001 over
three decades: 5× fewer values for the same peaks. The search is scipy's differential
evolution (a small population: each member is a Monte Carlo), no polish (the yield is a step
function of the draws).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .design import Design
from .design_space import free_box
from .tolerancing import tolerance

ROBUST_KINDS = ("yield", "p95")
#: Senses of the objectives a robust search takes (+1 minimised).
ROBUST_OBJECTIVES = {"peak_ft_db": 1.0, "ft_reduction_db": -1.0, "peak_power_mean_w": -1.0}
#: Points of a candidate's local grid, and its span around the target f_n (× f_n).
LOCAL_POINTS = 401
LOCAL_SPAN = (0.55, 1.6)
POPULATION_PER_DIMENSION = 6
GENERATIONS = 16


def local_grid(design: Design) -> np.ndarray:
    """Frequencies [Hz] around the design's target natural frequency β·f_n,b, inside its band:
    where its peaks are."""
    f_n = design.beta * design.f_nb
    lo = max(design.f_min, LOCAL_SPAN[0] * f_n)
    hi = min(design.f_max, max(LOCAL_SPAN[1] * f_n, 1.05 * design.f_nb))
    return np.geomspace(lo, hi, LOCAL_POINTS)


def robust_score(t, objective: str, kind: str) -> tuple[float, float, float]:
    """``(score to minimise, yield, robust value)`` of a :class:`~vibring_core.tolerancing.
    Tolerance` ``t``."""
    sense = ROBUST_OBJECTIVES[objective]
    values = np.asarray(t.metrics[objective], dtype=float)
    sound = (np.asarray(t.metrics["verdict"]) == 0) & np.isfinite(values)
    share = float(np.mean(sound))
    worst = np.sort(np.where(sound, sense * values, np.inf))
    p95 = float(worst[int(np.ceil(0.95 * worst.size)) - 1])  # nearest rank: no inf − inf
    if kind == "yield":
        middle = float(np.median(sense * values[sound])) if sound.any() else 1e3
        return (1.0 - share) + 1e-4 * middle, share, sense * p95 if np.isfinite(p95) else None
    if not np.isfinite(p95):
        return 1e6 + (1.0 - share), share, None
    return p95, share, sense * p95


@dataclass(frozen=True)
class RobustResult:
    """The robust optimum (:func:`optimise_robust`).

    Attributes
    ----------
    design : Design
    kind : str
        ``"yield"`` or ``"p95"``.
    objective : str
    yield_sound : float
        Share of builds passing every check without a warning.
    percentiles : tuple of float
        The objective's 5/50/95 % over the builds.
    robust_value : float or None
        The 95th percentile (worse side) counting unsound builds as the worst: ``None`` where
        under 95 % of builds are sound.
    evaluations : int
        Candidates evaluated (each ``builds`` Monte Carlo builds).
    builds : int
    record : dict
        Free inputs, bounds, seed, spreads.
    """

    design: Design
    kind: str
    objective: str
    yield_sound: float
    percentiles: tuple
    robust_value: float | None
    evaluations: int
    builds: int
    record: dict


def evaluate_builds(design: Design, spreads: dict, builds: int, seed: int):
    """The tolerance of ``design`` on its :func:`local_grid` (the robust search's view)."""
    return tolerance(design, spreads, n=builds, seed=seed, frequency_hz=local_grid(design))


def optimise_robust(design: Design, spreads: dict, free=Design.optimiser_free(),
                    objective: str = "peak_ft_db", robust: str = "yield", builds: int = 500,
                    bounds: dict | None = None, seed: int = 0) -> RobustResult:
    """The design over ``free`` whose builds under ``spreads`` do best (module docstring).

    Parameters
    ----------
    design : Design
        Every other input.
    spreads : dict
        As :func:`~vibring_core.tolerance` takes them (at least one).
    free, bounds, seed
        As :func:`~vibring_core.optimise`; ``seed`` also seeds the builds (common random
        numbers).
    objective : str
        One of :data:`ROBUST_OBJECTIVES`.
    robust : {"yield", "p95"}
    builds : int
        Monte Carlo builds a candidate, in [50, 20000].

    Raises
    ------
    ValueError
        An unknown objective, kind or input, bad bounds, no spreads, a bad build count.
    """
    from scipy.optimize import differential_evolution

    if robust not in ROBUST_KINDS:
        raise ValueError(f"robust must be one of {', '.join(map(repr, ROBUST_KINDS))}; got "
                         f"{robust!r}")
    if objective not in ROBUST_OBJECTIVES:
        raise ValueError(f"objective must be one of {', '.join(ROBUST_OBJECTIVES)} for a "
                         f"robust search; got {objective!r}")
    if not spreads:
        raise ValueError("a robust search needs spreads (e.g. kappa ±2 %, capacitance ±5 %)")
    if (isinstance(builds, bool) or not isinstance(builds, (int, np.integer))
            or not 50 <= builds <= 20_000):
        raise ValueError(f"builds must be an integer in [50, 20000]; got {builds!r}")
    free = tuple(free)
    box = free_box(design, free, bounds)
    evaluate_builds(design, spreads, 50, seed)  # the spreads' own errors, said at once
    count = [0]

    def candidate(u) -> Design:
        values = {name: float(lo + (hi - lo) * min(max(x, 0.0), 1.0))
                  for name, (lo, hi), x in zip(free, box, u)}
        return design.copy(**values)

    def score(u) -> float:
        count[0] += 1
        try:
            d = candidate(u)
            t = evaluate_builds(d, spreads, builds, seed)
        except ValueError:  # a combination the model refuses: the worst score
            return 2e6
        return robust_score(t, objective, robust)[0]

    found = differential_evolution(score, [(0.0, 1.0)] * len(free),
                                   popsize=POPULATION_PER_DIMENSION, maxiter=GENERATIONS,
                                   tol=1e-8, seed=seed, polish=False, init="latinhypercube")
    best = candidate(found.x)
    t = evaluate_builds(best, spreads, builds, seed)
    _, share, value = robust_score(t, objective, robust)
    return RobustResult(design=best, kind=robust, objective=objective, yield_sound=share,
                        percentiles=tuple(float(x) for x in t.percentiles[objective]),
                        robust_value=value, evaluations=count[0], builds=builds,
                        record={"free": free, "bounds": dict(zip(free, box)), "seed": seed,
                                "spreads": dict(spreads)})
