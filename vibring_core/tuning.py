"""Optimal shunt tuning: the circuit values of least peak ``|FT|`` over the band.

A deterministic Nelder-Mead search in the logarithms of the circuit values (``R``; ``R, L``;
``R`` and the stability margin ``c − 1`` of a negative capacitance), started at the tuning
rule and restarted from its own result until a restart gains nothing, on the exact peak of
:func:`vibring_core.circuit.peak_ft_db`. The peak of ``|FT|`` is the larger of the mode's two
peaks near the optimum (a ridge in the values), which is why a simplex search is used, not
a gradient.
"""

from __future__ import annotations

import math

import numpy as np

from .circuit import Circuit, peak_ft_db, rule_circuit
from .shunt import NEGATIVE_CAPACITANCE_MIN_MARGIN, negative_capacitance_limit

#: Stop when the simplex spans less than this in every log value, and its peaks within
#: :data:`TOLERANCE_DB`.
X_TOLERANCE = 1e-7
TOLERANCE_DB = 1e-7
MAX_EVALUATIONS = 2000


def nelder_mead(objective, start, step: float = 0.25, max_evaluations: int = MAX_EVALUATIONS,
                x_tolerance: float = X_TOLERANCE, f_tolerance: float = TOLERANCE_DB
                ) -> tuple[np.ndarray, float, int]:
    """Minimise ``objective`` from ``start`` (Nelder & Mead 1965, standard coefficients).

    Returns ``(x, f(x), evaluations)``. Deterministic: the first simplex steps ``step`` along
    each axis.
    """
    start = np.asarray(start, dtype=float)
    n = start.size
    simplex = [start] + [start + step * np.eye(n)[i] for i in range(n)]
    values = [objective(x) for x in simplex]
    evaluations = n + 1
    while evaluations < max_evaluations:
        order = np.argsort(values)
        simplex = [simplex[i] for i in order]
        values = [values[i] for i in order]
        spread = max(np.max(np.abs(x - simplex[0])) for x in simplex[1:])
        if spread <= x_tolerance and values[-1] - values[0] <= f_tolerance:
            break
        centroid = np.mean(simplex[:-1], axis=0)
        worst = simplex[-1]
        reflected = centroid + (centroid - worst)
        f_r = objective(reflected)
        evaluations += 1
        if f_r < values[0]:
            expanded = centroid + 2.0 * (centroid - worst)
            f_e = objective(expanded)
            evaluations += 1
            simplex[-1], values[-1] = (expanded, f_e) if f_e < f_r else (reflected, f_r)
        elif f_r < values[-2]:
            simplex[-1], values[-1] = reflected, f_r
        else:
            outside = f_r < values[-1]
            contracted = centroid + (0.5 if outside else -0.5) * (centroid - worst)
            f_c = objective(contracted)
            evaluations += 1
            if f_c < (f_r if outside else values[-1]):
                simplex[-1], values[-1] = contracted, f_c
            else:  # shrink towards the best
                for i in range(1, n + 1):
                    simplex[i] = simplex[0] + 0.5 * (simplex[i] - simplex[0])
                    values[i] = objective(simplex[i])
                evaluations += n
    best = int(np.argmin(values))
    return simplex[best], values[best], evaluations


def _to_circuit(base: Circuit, capacitance: float, v: np.ndarray, limit: float) -> Circuit:
    """The circuit of the search point ``v``; a ``−C_n`` keeps ``c`` at least
    :data:`NEGATIVE_CAPACITANCE_MIN_MARGIN` above the ring's stability limit ``limit``."""
    if base.shunt == "negative_capacitance":
        ratio = limit * (1.0 + NEGATIVE_CAPACITANCE_MIN_MARGIN) + math.exp(v[1])
        return base.with_values((math.exp(v[0]), ratio * capacitance))
    return base.with_values(np.exp(v))


def _from_circuit(c: Circuit, capacitance: float, limit: float) -> np.ndarray:
    if c.shunt == "negative_capacitance":
        margin = (c.negative_capacitance / capacitance
                  - limit * (1.0 + NEGATIVE_CAPACITANCE_MIN_MARGIN))
        return np.array([math.log(c.resistance), math.log(max(margin, 1e-6))])
    return np.log(np.array(c.values()))


def optimal_circuit(shunt: str, t, capacitance: float, band: tuple[float, float]
                    ) -> tuple[Circuit, dict]:
    """The circuit values of least peak ``|FT|`` [dB] over ``band`` for the ring ``t``.

    Returns the circuit (``tuning="optimal"``) and a record: ``peak_ft_db``, ``rule_peak_ft_db``
    and ``evaluations``.
    """
    rule = rule_circuit(shunt, t, capacitance)
    base = Circuit(shunt, "optimal", rule.resistance, rule.inductance,
                   rule.negative_capacitance, rule.modal_coupling)

    limit = float(negative_capacitance_limit(t.kappa, t.k_sc, t.k_cage, t.g))

    def objective(v):
        value = peak_ft_db(t, capacitance, _to_circuit(base, capacitance, v, limit), band)
        return value if math.isfinite(value) else math.inf

    v = _from_circuit(rule, capacitance, limit)
    rule_db = objective(v)
    best, total = rule_db, 1
    for _ in range(6):  # restart from the result until a restart gains nothing
        v, value, used = nelder_mead(objective, v)
        total += used
        gained = best - value
        best = min(best, value)
        if gained <= TOLERANCE_DB:
            break
    return _to_circuit(base, capacitance, v, limit), {
        "peak_ft_db": best, "rule_peak_ft_db": rule_db, "evaluations": total}
