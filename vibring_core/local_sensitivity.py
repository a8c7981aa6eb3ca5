"""Which knob matters: how far peak FT moves when each input moves alone by ± its tolerance
(one-at-a-time, local sensitivities; the explorer's tornado chart and the report's table).

Two meanings of "this input moves" (:data:`MODES`): **as built** (each part of the ring as
built moves alone, the circuit's values fixed: what manufacturing scatters;
:func:`ring_sensitivity`) or **re-tuned** (each design input moves and Table 10 re-tunes the
ring and its circuit to it, as a slider does; :func:`design_sensitivity`). The global,
variance-based counterpart under a tolerance spread is
:mod:`vibring_core.global_sensitivity` (Sobol indices).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .design import Design
from .design_space import sample_peak_ft
from .ring import Driveline, Ring
from .units import ENGINEERING, UnitSystem

#: Input → (width, "relative" or "absolute") where no spread is set for it, declared with each
#: input (``Spec.tolerance``). F_in has none: FT is a ratio of forces and does not depend on it.
DEFAULT_TOLERANCES = Design.default_tolerances()

#: The parts of the ring as built (and of its driveline) a sensitivity "as built" moves, each
#: where the ring has it: part → (width, kind, symbol). What manufacturing scatters.
AS_BUILT_TOLERANCES = {
    "kappa": (0.02, "relative", "κ"), "k_sc": (0.05, "relative", "k_sc"),
    "k_cage": (0.05, "relative", "k_cage"), "capacitance": (0.05, "relative", "C"),
    "resistance": (0.05, "relative", "R"), "time_constant": (0.05, "relative", "RC"),
    "inductance": (0.05, "relative", "L"), "negative_capacitance": (0.05, "relative", "C_n"),
    "link_stiffness": (0.10, "relative", "k_bl"), "k_b": (0.10, "relative", "k_b"),
    "f_nb": (0.05, "relative", "f_n,b"), "eta_b": (0.002, "absolute", "η_b"),
}

#: The two meanings of "this input moves": a part of the ring as built moves with the circuit
#: fixed (what manufacturing does), or the design intent moves and the ring and its circuit
#: are re-tuned to it (what moving a slider does).
MODES = ("as built", "re-tuned")


@dataclass(frozen=True)
class Sensitivity:
    """One-at-a-time sensitivities of the peak force transmissibility.

    Attributes
    ----------
    names : tuple of str
        The inputs (re-tuned) or parts (as built) moved, largest effect first.
    tolerances : tuple
        Each one's ``(symbol, width, kind, SI unit)``: its tolerance, ``kind`` ``"relative"``
        or ``"absolute"`` (``width`` then in the SI unit); :meth:`labels` writes them.
    low, high : ndarray
        Peak FT change [dB] with it at ``value − tol`` / ``value + tol``; ``nan`` where the
        move leaves the ring unstable or its mode undamped (no finite peak).
    nominal : float
        The unmoved peak FT [dB].
    mode : str
        ``"as built"`` or ``"re-tuned"`` (:data:`MODES`).
    """

    names: tuple
    tolerances: tuple
    low: np.ndarray
    high: np.ndarray
    nominal: float
    mode: str = MODES[0]

    def labels(self, units: UnitSystem = ENGINEERING) -> tuple[str, ...]:
        """Each input or part with its tolerance, as shown in ``units``: ``κ ±2 %``,
        ``η_b ±0.002``, ``φ ±1 deg`` (``κ ±0.02`` in SI, a relative tolerance a fraction)."""
        return tuple(f"{symbol} {tolerance_text(width, kind, unit, units)}"
                     for symbol, width, kind, unit in self.tolerances)


def tolerance_text(width: float, kind: str, si_unit: str = "-",
                   units: UnitSystem = ENGINEERING) -> str:
    """A tolerance as shown in ``units``: ``±2 %`` (relative; ``±0.02`` in SI), ``±1 deg``
    (absolute, ``width`` [``si_unit``] in the unit ``units`` shows)."""
    if kind == "relative":
        return f"±{units.fraction(width)}"
    return f"±{units.text(width, si_unit, '.3g')}"


def _largest_first(names, tolerances, low, high, nominal, mode) -> Sensitivity:
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    size = np.nan_to_num(np.maximum(np.abs(low), np.abs(high)), nan=np.inf)
    order = np.argsort(-size, kind="stable")  # a move with no finite peak counts as largest
    return Sensitivity(tuple(names[i] for i in order), tuple(tolerances[i] for i in order),
                       low[order], high[order], float(nominal), mode)


def design_sensitivity(design: Design, tolerances: dict | None = None) -> Sensitivity:
    """Peak FT change [dB] for each design input moved alone by ± its tolerance, the ring and
    its circuit re-tuned to it (Table 10 from step 1), in one batched call
    (:func:`~vibring_core.design_space.sample_peak_ft`, exact peaks).

    Parameters
    ----------
    design : Design
    tolerances : dict, optional
        Input → ``(width, "relative" | "absolute")`` [SI for absolute], over
        :data:`DEFAULT_TOLERANCES`. A move is clipped to the input's bounds.
    """
    widths = {**DEFAULT_TOLERANCES, **(tolerances or {})}
    names = [n for n in widths if getattr(design, n) is not None]
    nominal = {n: float(getattr(design, n)) for n in names}
    rows = 2 * len(names)
    columns = {n: np.full(rows + 1, nominal[n]) for n in names}
    for i, name in enumerate(names):
        width, kind = widths[name]
        step = width * abs(nominal[name]) if kind == "relative" else width
        low, high = Design.param[name].bounds
        columns[name][2 * i] = max(nominal[name] - step, low)
        columns[name][2 * i + 1] = min(nominal[name] + step, high)
    peaks = sample_peak_ft(design, **columns)
    base = float(peaks[-1])
    tolerances = [(Design.param[n].spec.symbol, *widths[n], Design.param[n].spec.unit)
                  for n in names]
    return _largest_first(names, tolerances, peaks[0:rows:2] - base, peaks[1:rows:2] - base, base,
                          MODES[1])


def ring_sensitivity(ring: Ring, line: Driveline, settings: dict | None = None,
                     reference_hz: float | None = None) -> Sensitivity:
    """Peak FT change [dB] for each part of :data:`AS_BUILT_TOLERANCES` the ring (or its
    driveline) has, moved alone, everything else as built and the circuit's values fixed;
    each build evaluated by :func:`~vibring_core.study.ring_spectra` (exact peaks; ~25
    builds, ~30 ms). A move that takes a part outside its range, leaves the ring unstable or
    its mode undamped is ``nan``.

    Parameters
    ----------
    ring : Ring
    line : Driveline
    settings : dict, optional
        The grid, ratings and options (design input names, SI), as for ``ring_spectra``.
    reference_hz : float, optional
        Where the force transfer is stated [Hz] (a design's target f_n).
    """
    from .study import ring_spectra

    def peak(r, d) -> float:
        try:
            value = ring_spectra(r, d, settings=settings, reference_hz=reference_hz
                                 ).summary.peak_ft_db
        except ValueError:  # unstable, or the mode left undamped
            return math.nan
        return math.nan if value is None else value

    base = peak(ring, line)
    names, labels, low, high = [], [], [], []
    for name, (width, kind, symbol) in AS_BUILT_TOLERANCES.items():
        owner = ring if hasattr(ring, name) else line
        value = getattr(owner, name)
        if value is None:
            continue
        moved = []
        for sign in (-1.0, 1.0):
            new = value * (1.0 + sign * width) if kind == "relative" else value + sign * width
            try:
                changed = dataclasses.replace(owner, **{name: max(new, 0.0)})
            except ValueError:  # outside the part's range: not a build
                moved.append(math.nan)
                continue
            moved.append(peak(changed, line) if owner is ring else peak(ring, changed))
        names.append(name)
        labels.append((symbol, width, kind, "-"))  # the one absolute one, η_b, a ratio
        low.append(moved[0] - base)
        high.append(moved[1] - base)
    return _largest_first(names, labels, low, high, base, MODES[0])


def sensitivity(design: Design, tolerances: dict | None = None,
                mode: str = "as built") -> Sensitivity:
    """Peak FT change [dB] for each input moved alone by ± its tolerance, in ``mode``.

    ``"as built"``: the parts of the ring ``design`` builds, moved by
    :func:`spectra_sensitivity` of its result (the ring, grid and target f_n
    :func:`~vibring_core.study.compute_spectra` evaluates); ``"re-tuned"``: the design inputs, by
    :func:`design_sensitivity` (``tolerances`` applies there). The resonant shunt's C ±5 %
    moves its peak FT by ~0.5 dB as built and by < 0.01 dB re-tuned: the difference is the
    point.

    Raises
    ------
    ValueError
        For a ``mode`` not in :data:`MODES`.
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(map(repr, MODES))}; got {mode!r}")
    if mode == MODES[1]:
        return design_sensitivity(design, tolerances)
    from .study import compute_spectra

    return spectra_sensitivity(compute_spectra(design))


def spectra_sensitivity(spectra) -> Sensitivity:
    """:func:`ring_sensitivity` of the hardware a result evaluated (``spectra.ring`` in
    ``spectra.driveline``, on its grid, at its reference frequency): the same built ring
    its checks judge, whether a design derived it or it was given by its parts."""
    if spectra.ring is None or spectra.driveline is None:
        raise ValueError("spectra must carry the ring and driveline it evaluated; got none")
    settings = {n: spectra.inputs[n] for n in ("f_min", "f_max", "points")}
    return ring_sensitivity(spectra.ring, spectra.driveline, settings,
                            spectra.derived.f_n_target_hz)
