"""Identify the ring's parts from all load-frame tests at once, with honest uncertainty.

Every dwell of every record gives a measured complex stiffness with its scatter; the parts
``k_cage, k_sc, k_bl, kappa, capacitance`` (and the cage's loss factor ``eta_cage``) are the
weighted least-squares fit of :func:`~.model.setup_stiffness` to all of them
(:func:`scipy.optimize.least_squares`, trust-region reflective, in log coordinates for the
positive parts and the logit of κ², so one step size suits parts that differ by decades).

Uncertainty: the covariance is ``(JᵀJ)⁻¹`` of the weighted residuals at the optimum, scaled by
the reduced χ² where it exceeds 1 (a misfit beyond the measured scatter widens every error
bar), or always where a record states no scatter (then each such record's scatter is first
estimated from its own residuals and the fit repeated). What the tests cannot tell apart is
found from the singular values of ``J``: a direction of the parts the data leave wider than
:data:`NULL_STD` (in log units: a factor 1.65) is unidentified, and a part with a share of
over :data:`NULL_SHARE` of its variation along such a direction is *not identifiable* (its
``std`` is ``None``: unbounded, not a large number). Combinations of the parts that *are*
identified (the ring's static stiffness, κ_eff, …) are reported with their own errors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import cage, stack
from ..ring import Driveline, Ring, natural_frequency
from .model import link_factor, setup_stiffness
from .records import LoadRecord, RecordError, check_campaign

#: The parts that can be identified, their units and meaning.
FREE_PARTS = {
    "k_cage": ("N/m", "the cage's radial stiffness k_cage (eq 42)"),
    "k_sc": ("N/m", "the stack's own short-circuit stiffness k_sc (eq 12)"),
    "k_bl": ("N/m", "the links' blocking stiffness k_bl (Table 8)"),
    "kappa": ("-", "the stack's own coupling factor κ (eqs 18-19)"),
    "capacitance": ("F", "the free stack capacitance C (eq 10)"),
    "eta_cage": ("-", "the cage's loss factor η_cage (not in eq 42: reported, not in the ring)"),
}
#: A direction of the parts known no better than this (1σ, log units) is unidentified.
NULL_STD = 0.5
#: A part with more than this share of its variation along unidentified directions is not
#: identifiable.
NULL_SHARE = 0.01
#: The weight of the first guess in the fit (a prior of 100 log units' width: it holds
#: only what the data leave free, and its rows are left out of the covariance).
PRIOR_WEIGHT = 1e-2
_POSITIVE = ("k_cage", "k_sc", "k_bl", "capacitance")


def _to_u(name: str, value: float) -> float:
    if name in _POSITIVE:
        return math.log(value)
    if name == "kappa":
        q = value * value
        return math.log(q / (1.0 - q))
    return value


def _from_u(name: str, u):
    if name in _POSITIVE:
        return np.exp(u)
    if name == "kappa":
        return np.sqrt(1.0 / (1.0 + np.exp(-u)))
    return u


def _du(name: str, value: float) -> float:
    """d(value)/du at ``value``."""
    if name in _POSITIVE:
        return value
    if name == "kappa":
        return 0.5 * value * (1.0 - value * value)
    return 1.0


@dataclass(frozen=True)
class Identification:
    """The identified ring (:func:`identify`).

    Attributes
    ----------
    parameters : dict
        ``name → {"value", "std", "unit", "free"}`` (SI; ``std`` ``None`` where not
        identifiable or fixed).
    correlation : dict
        ``{"names": [...], "matrix": [[...]]}`` of the identifiable free parts.
    identifiable : dict
        ``name → bool`` for the free parts.
    combinations : list of dict
        Identified combinations of the parts (``name``, ``meaning``, ``value``, ``std``,
        ``unit``, ``identified``).
    residuals : list of dict
        Per record and dwell: measured and fitted stiffness, the normalised residual.
    ring : Ring
        The calibrated ring, with the circuit of ``circuit_note``.
    driveline : Driveline
        The driveline it is evaluated in.
    chi2_reduced : float
        ``Σ r²/(n − p)``.
    notes : list of str
        What the fit could not tell apart, in words.
    """

    parameters: dict
    correlation: dict
    identifiable: dict
    combinations: list
    residuals: list
    ring: Ring
    driveline: Driveline
    chi2_reduced: float
    circuit_note: str
    notes: list = field(default_factory=list)
    records: tuple = ()
    fitted: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The JSON of ``vibring identify`` (SI values)."""
        return {"parameters": self.parameters, "correlation": self.correlation,
                "identifiable": self.identifiable, "combinations": self.combinations,
                "residuals": self.residuals, "chi2_reduced": self.chi2_reduced,
                "notes": self.notes, "circuit": self.circuit_note,
                "ring": self.ring.to_dict(), "driveline": self.driveline.to_dict()}

    def model_stiffness(self, record: LoadRecord, frequency_hz) -> np.ndarray:
        """The fitted model's stiffness [N/m] for ``record``'s set-up on ``frequency_hz``."""
        return _model(record, self.fitted, frequency_hz)


def _model(record: LoadRecord, parts: dict, frequency_hz=None):
    f = record.frequency_hz if frequency_hz is None else np.asarray(frequency_hz, float)
    return setup_stiffness(record.test, f, link_angle=record.link_angle,
                           **{k: parts[k] for k in ("k_cage", "k_sc", "k_bl", "kappa",
                                                    "capacitance", "eta_cage")},
                           shunt=record.shunt, resistance=record.resistance,
                           inductance=record.inductance,
                           negative_capacitance=record.negative_capacitance)


def _median_real(records, test, shunt=None):
    ks = [r.stiffness for r in records if r.test == test and r.shunt == shunt]
    return float(np.median(np.concatenate(ks).real)) if ks else None


def _start(records: list[LoadRecord], start: Ring) -> dict:
    """First guesses: from the cage, blocked, short and open tests where given, else the
    start ring's parts."""
    g = float(link_factor(records[0].link_angle))
    parts = {"k_cage": start.k_cage, "k_sc": start.k_sc, "kappa": start.kappa,
             "k_bl": start.link_stiffness or 20.0 * start.k_sc,
             "capacitance": start.capacitance or 1e-6, "eta_cage": 0.0}
    cage_k = [r.stiffness for r in records if r.test == "cage"]
    if cage_k:
        k = np.concatenate(cage_k)
        parts["k_cage"] = max(float(np.median(k.real)), 1e-3 * start.k_sc)
        parts["eta_cage"] = float(np.median(k.imag / k.real))
    kc = parts["k_cage"]
    blocked = _median_real(records, "blocked")
    if blocked is not None and blocked > kc:
        parts["k_bl"] = (blocked - kc) / g
    short, open_ = _median_real(records, "ring", "short"), _median_real(records, "ring", "open")
    k_bl = parts["k_bl"]
    if short is not None and short > kc:
        k_sc_eff = (short - kc) / g
        own = 1.0 / (1.0 / k_sc_eff - 1.0 / k_bl) if k_sc_eff < k_bl else None
        if own is not None:
            parts["k_sc"] = own
            if open_ is not None and open_ > short:
                kap2_eff = 1.0 - (short - kc) / (open_ - kc)
                kap2 = kap2_eff * (own + k_bl) / k_bl
                if 0.0 < kap2 < 0.99:
                    parts["kappa"] = math.sqrt(kap2)
    return parts


class _Problem:
    """The weighted residuals of every dwell, as a function of the free parts' ``u``."""

    def __init__(self, records, free, fixed, scatter, anchor):
        self.records, self.free, self.fixed = records, list(free), dict(fixed)
        self.anchor = np.asarray(anchor, dtype=float)
        self.scatter = scatter  # per record: the std of each dwell [N/m]
        self.measured = [r.stiffness for r in records]

    def parts(self, u) -> dict:
        out = dict(self.fixed)
        for name, value in zip(self.free, u):
            out[name] = float(_from_u(name, value))
        return out

    def residuals(self, u) -> np.ndarray:
        p = self.parts(u)
        out = []
        for rec, k, s in zip(self.records, self.measured, self.scatter):
            d = (_model(rec, p) - k) / s
            out.append(d.real)
            out.append(d.imag)
        # The anchor: a pull of PRIOR_WEIGHT towards the first guess, which holds the
        # directions the data leave free where they started and moves nothing the data fix.
        out.append(PRIOR_WEIGHT * (np.asarray(u) - self.anchor))
        r = np.concatenate(out)
        return np.where(np.isfinite(r), r, 1e12)


def _solve(problem: _Problem, u0):
    from scipy.optimize import least_squares

    return least_squares(problem.residuals, u0, method="trf", jac="3-point", x_scale="jac",
                         xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=400 * (len(u0) + 1))


def _capacitance_start(problem: _Problem, u0: np.ndarray) -> np.ndarray:
    """The best of a log grid of C (1 nF-100 µF) as C's first guess: the loss peaks' place
    sets C·R, and a local search from a far C may stall."""
    if "capacitance" not in problem.free:
        return u0
    i = problem.free.index("capacitance")
    best, best_u = math.inf, u0
    for c in np.geomspace(1e-9, 1e-4, 31):
        u = u0.copy()
        u[i] = math.log(c)
        cost = float(np.sum(problem.residuals(u) ** 2))
        if cost < best:
            best, best_u = cost, u
    return best_u


def _uses_capacitance(records) -> bool:
    return any(r.test == "ring" and r.shunt not in ("short", "open") for r in records)


def _combinations(problem: _Problem, u, cov_u, null_dirs, g) -> list:
    """Identified combinations of the parts, each with its error from the covariance."""
    def kappa_eff(p):
        return float(cage.link_compliance(p["kappa"], p["k_sc"], p["k_bl"])[0])

    def k_sc_eff(p):
        return float(cage.link_compliance(p["kappa"], p["k_sc"], p["k_bl"])[1])

    table = [
        ("ring_short_n_per_m", "N/m", "the ring's stiffness, stacks short-circuited "
         "(k_cage + G k_sc,eff)", lambda p: p["k_cage"] + g * k_sc_eff(p)),
        ("ring_open_n_per_m", "N/m", "the ring's stiffness, stacks open "
         "(k_cage + G k_sc,eff/(1 − κ_eff²))",
         lambda p: p["k_cage"] + g * k_sc_eff(p) / (1.0 - kappa_eff(p) ** 2)),
        ("ring_blocked_n_per_m", "N/m", "the ring's stiffness, stacks blocked "
         "(k_cage + G k_bl)", lambda p: p["k_cage"] + g * p["k_bl"]),
        ("stack_seen_n_per_m", "N/m", "the stack seen through its links, k_sc,eff",
         k_sc_eff),
        ("kappa_eff", "-", "the coupling seen through the links, κ_eff", kappa_eff),
    ]
    out = []
    base = problem.parts(u)
    for name, unit, meaning, fn in table:
        value = fn(base)
        grad = np.zeros(len(u))
        for j in range(len(u)):
            h = 1e-6 * max(1.0, abs(u[j]))
            up, dn = u.copy(), u.copy()
            up[j] += h
            dn[j] -= h
            grad[j] = (fn(problem.parts(up)) - fn(problem.parts(dn))) / (2 * h)
        if not np.any(grad):
            continue  # fixed parts only
        norm = float(np.linalg.norm(grad))
        share = float(np.sum((null_dirs.T @ grad) ** 2)) / norm ** 2 if null_dirs.size else 0.0
        ok = share <= NULL_SHARE
        std = float(math.sqrt(max(grad @ cov_u @ grad, 0.0))) if ok else None
        out.append({"name": name, "meaning": meaning, "unit": unit, "value": value,
                    "std": std, "identified": ok})
    return out


def tuned_circuit(parts: dict, link_angle: float, line: Driveline) -> dict:
    """A resistor tuned by eq 30 to the calibrated stack at the driveline's natural frequency
    with this ring (two fixed-point passes from the short-circuited ring)."""
    kap_eff, _ = cage.link_compliance(parts["kappa"], parts["k_sc"], parts["k_bl"])
    resistance = 0.0
    for _ in range(3):
        ring = _ring(parts, link_angle, {"shunt": "resistive", "resistance": resistance})
        f_n = natural_frequency(ring, line)
        if not math.isfinite(f_n):
            break
        resistance = float(stack.optimal_resistance(kap_eff, f_n, parts["capacitance"]))
    return {"shunt": "resistive", "resistance": resistance}


def _ring(parts: dict, link_angle: float, circuit: dict, deflection_ratio=None) -> Ring:
    extra = {} if deflection_ratio is None else {"deflection_ratio": deflection_ratio}
    k_bl = parts["k_bl"]
    return Ring(kappa=parts["kappa"], k_sc=parts["k_sc"], k_cage=parts["k_cage"],
                link_angle=link_angle, capacitance=parts["capacitance"],
                link_stiffness=None if math.isinf(k_bl) else k_bl, **circuit, **extra)


def identify(records: list[LoadRecord], free=None, start: Ring | None = None,
             driveline: Driveline | None = None) -> Identification:
    """The ring's parts from every test at once (module docstring).

    Parameters
    ----------
    records : list of LoadRecord
        One ring's tests (:func:`~.records.read_records`).
    free : iterable of str, optional
        The parts to identify, of :data:`FREE_PARTS`; default all of them. The others keep
        the start ring's values (``eta_cage``: 0).
    start : Ring, optional
        The first guess and the fixed parts; its circuit, if it has one with a capacitance,
        becomes the calibrated ring's (the prototype's circuit as built). Default: the
        default design's ring, and a resistor tuned to the calibrated ring
        (:func:`tuned_circuit`).
    driveline : Driveline, optional
        Where the calibrated ring is evaluated; default :class:`~vibring_core.Driveline`.

    Raises
    ------
    ValueError
        An unknown free part, a part the tests cannot reach at all, or records of more than
        one ring.
    """
    check_campaign(records)
    line = Driveline() if driveline is None else driveline
    if start is None:
        from ..design import Design

        start_ring, keep_circuit = Design().build()[0], False
    else:
        start_ring, keep_circuit = start, start.time_constant is None
    free = list(FREE_PARTS) if free is None else list(dict.fromkeys(free))
    unknown = [n for n in free if n not in FREE_PARTS]
    if unknown:
        raise ValueError(f"free part {unknown[0][:40]!r} is not one of "
                         f"{', '.join(FREE_PARTS)}")
    if not free:
        raise ValueError(f"free must name at least one of {', '.join(FREE_PARTS)}")
    link_angle = records[0].link_angle
    g = float(link_factor(link_angle))
    guess = _start(records, start_ring)
    fixed = {k: guess[k] if k in free else _fixed_value(k, start_ring) for k in FREE_PARTS}
    scatter = [np.where(r.stiffness_std > 0, r.stiffness_std, np.abs(r.stiffness))
               * (1.0 if r.scatter_measured else 1e-2) for r in records]
    u0 = np.array([_to_u(n, guess[n]) for n in free])
    problem = _Problem(records, free, fixed, scatter, u0)
    u0 = _capacitance_start(problem, u0)
    problem.anchor = u0
    res = _solve(problem, u0)
    if not all(r.scatter_measured for r in records):
        # Each unmeasured record's scatter from its own residuals, then fit again.
        r_all = res.fun
        at = 0
        for i, rec in enumerate(records):
            n = 2 * len(rec.dwells)
            if not rec.scatter_measured:
                rms = math.sqrt(float(np.mean(r_all[at:at + n] ** 2)))
                scatter[i] = scatter[i] * max(rms, 1e-12)
            at += n
        problem = _Problem(records, free, fixed, scatter, u0)
        res = _solve(problem, res.x)
    u = res.x
    n_par = len(free)
    n_res = res.fun.size - n_par  # the data's rows, the anchor's left out
    fun, jac = res.fun[:n_res], res.jac[:n_res]
    dof = max(n_res - n_par, 1)
    chi2 = float(np.sum(fun ** 2) / dof)
    all_measured = all(r.scatter_measured for r in records)
    scale = max(chi2, 1.0) if all_measured else chi2
    _, s, vt = np.linalg.svd(jac, full_matrices=False)
    with np.errstate(divide="ignore"):
        dir_std = np.where(s > 0, math.sqrt(scale) / np.where(s > 0, s, 1.0), np.inf)
    null = dir_std > NULL_STD
    keep = ~null
    null_dirs = vt[null].T  # columns: unidentified directions in u
    cov_u = (vt[keep].T / s[keep] ** 2) @ vt[keep] * scale
    parts = problem.parts(u)
    parameters, identifiable, stds = {}, {}, {}
    for j, name in enumerate(free):
        share = float(np.sum(null_dirs[j] ** 2)) if null_dirs.size else 0.0
        identifiable[name] = share <= NULL_SHARE
        stds[name] = (abs(_du(name, parts[name])) * math.sqrt(cov_u[j, j])
                      if identifiable[name] else None)
    for name, (unit, meaning) in FREE_PARTS.items():
        value = parts[name]
        parameters[name] = {"value": None if math.isinf(value) else value,
                            "std": stds.get(name), "unit": unit, "free": name in free,
                            "meaning": meaning}
    names = [n for n in free if identifiable[n]]
    idx = [free.index(n) for n in names]
    sub = cov_u[np.ix_(idx, idx)]
    d = np.sqrt(np.diag(sub))
    corr = sub / np.outer(d, d) if len(idx) else sub
    correlation = {"names": names, "matrix": [[round(float(c), 6) for c in row]
                                              for row in corr]}
    combinations = _combinations(problem, u, cov_u, null_dirs, g)
    notes = _notes(free, identifiable, combinations, records)
    residuals = []
    at = 0
    for rec in records:
        model = _model(rec, parts)
        n = len(rec.dwells)
        rr, ri = fun[at:at + n], fun[at + n:at + 2 * n]
        at += 2 * n
        residuals.append({"source": rec.source, "test": rec.label, "dwells": [
            {"frequency_hz": d.frequency_hz, "measured_real": d.stiffness.real,
             "measured_imag": d.stiffness.imag, "fitted_real": float(m.real),
             "fitted_imag": float(m.imag), "normalised_real": float(a),
             "normalised_imag": float(b)}
            for d, m, a, b in zip(rec.dwells, model, rr, ri)]})
    if keep_circuit:
        circuit = {"shunt": start_ring.shunt, "resistance": start_ring.resistance,
                   "inductance": start_ring.inductance,
                   "negative_capacitance": start_ring.negative_capacitance}
        note = f"the start ring's {start_ring.shunt.replace('_', ' ')} circuit, as built"
    else:
        circuit = tuned_circuit(parts, link_angle, line)
        note = ("a resistor tuned by eq 30 to the calibrated stack at the driveline's natural "
                "frequency with this ring")
    deflection = next((r.deflection_ratio for r in records if r.deflection_ratio is not None),
                      start_ring.deflection_ratio)
    try:
        ring = _ring(parts, link_angle, circuit, deflection)
    except ValueError as exc:
        raise ValueError(f"the calibrated parts make no valid ring with {note}: {exc}") from None
    return Identification(parameters=parameters, correlation=correlation,
                          identifiable=identifiable, combinations=combinations,
                          residuals=residuals, ring=ring, driveline=line, chi2_reduced=chi2,
                          circuit_note=note, notes=notes, records=tuple(records),
                          fitted=parts)


def _fixed_value(name: str, ring: Ring) -> float:
    return {"k_cage": ring.k_cage, "k_sc": ring.k_sc, "kappa": ring.kappa,
            "k_bl": math.inf if ring.link_stiffness is None else ring.link_stiffness,
            "capacitance": ring.capacitance if ring.capacitance is not None else 1e-6,
            "eta_cage": 0.0}[name]


def _notes(free, identifiable, combinations, records) -> list:
    out = []
    lost = [n for n in free if not identifiable[n]]
    if lost:
        tests = sorted({r.label for r in records})
        found = [c["name"] for c in combinations if c["identified"]]
        out.append(f"{', '.join(lost)}: not identifiable from these tests ({'; '.join(tests)});"
                   f" what they do fix: {', '.join(found) if found else 'nothing more'}. "
                   "Add the tests that separate them (a cage test for k_cage, a blocked test "
                   "for k_bl, short and open for κ, a resistive shunt for C), or fix them "
                   "(--free).")
    return out


__all__ = ["FREE_PARTS", "Identification", "RecordError", "identify", "tuned_circuit"]
