"""Display transforms: a core result to the columns each plot draws.

The core is SI; this is where dB, µm and N/µm appear (display layer only).
"""

from __future__ import annotations

import numpy as np

from vibring_core.study import Spectra

N_PER_UM = 1e6  # N/m per N/µm


def ft_db(s: Spectra) -> np.ndarray:
    """Force transmissibility [dB]."""
    return s.force_transmissibility_db


def _gap_if_unbounded(values: np.ndarray) -> np.ndarray:
    """The undamped baseline is unbounded exactly at f_n,b: leave a gap there (NaN breaks the
    line in Bokeh and is ignored by auto-ranging) instead of an infinite sample."""
    return values if np.all(np.isfinite(values)) else np.where(np.isfinite(values), values,
                                                               np.nan)


def baseline_ft_db(s: Spectra) -> np.ndarray:
    with np.errstate(over="ignore"):
        return _gap_if_unbounded(20.0 * np.log10(np.abs(s.baseline_force_transmissibility)))


def compliance_um_per_n(s: Spectra) -> np.ndarray:
    """|c| [µm/N]."""
    return np.abs(s.dynamic_compliance) * 1e6


def baseline_compliance_um_per_n(s: Spectra) -> np.ndarray:
    return _gap_if_unbounded(np.abs(s.baseline_dynamic_compliance) * 1e6)


def ring_stiffness_n_per_um(s: Spectra) -> np.ndarray:
    """Re k~_vr [N/µm]."""
    return s.ring_stiffness.real / N_PER_UM


def stack_stiffness_n_per_um(s: Spectra) -> np.ndarray:
    """Re k~ [N/µm]."""
    return s.stack_stiffness.real / N_PER_UM


def power_mean_mw(s: Spectra) -> np.ndarray:
    """Mean electrical power [mW]."""
    return s.power_mean * 1e3


#: Each y axis shows the data with this fraction of its span added at either end (in log10 for
#: a log axis), as Bokeh's auto-ranging does by default.
RANGE_PADDING = 0.05


def axis_range(columns, log: bool = False) -> tuple[float, float] | None:
    """``(start, end)`` of a y axis showing every finite sample of ``columns`` (and only the
    positive ones on a log axis), padded by :data:`RANGE_PADDING`; ``None`` if none is shown.

    The explorer sets its y ranges from here, with the data, rather than letting BokehJS
    auto-range: an auto range changes during the paint that follows a data update, which
    makes BokehJS paint every plot a second time.
    """
    lo, hi = np.inf, -np.inf
    for column in columns:
        c = np.asarray(column)
        if c.size == 0:
            continue
        c_lo, c_hi = c.min(), c.max()  # NaN or inf only where a gap was left (rare)
        if log or not (np.isfinite(c_lo) and np.isfinite(c_hi)):
            keep = np.isfinite(c) & (c > 0.0) if log else np.isfinite(c)
            if not keep.any():
                continue
            c_lo, c_hi = c[keep].min(), c[keep].max()
        lo, hi = min(lo, float(c_lo)), max(hi, float(c_hi))
    if lo > hi:
        return None
    if log:
        lo, hi = np.log10(lo), np.log10(hi)
    span = hi - lo
    if span <= 0.0:  # a flat line: give it some room
        span = abs(hi) if hi != 0.0 else 1.0
    lo, hi = lo - RANGE_PADDING * span, hi + RANGE_PADDING * span
    return (float(10.0**lo), float(10.0**hi)) if log else (float(lo), float(hi))


#: Per plot: the primary quantity, which presets and the pinned reference overlay.
PRIMARY = {
    "ft": ft_db,
    "compliance": compliance_um_per_n,
    "loss": lambda s: s.ring_loss_factor,
    "power": power_mean_mw,
    "stiffness": ring_stiffness_n_per_um,
}


def columns(s: Spectra) -> dict[str, dict[str, np.ndarray]]:
    """The current design's columns of every plot (the overlays are added by the plots)."""
    return {
        "ft": {"y": ft_db(s), "baseline": baseline_ft_db(s)},
        "compliance": {"y": compliance_um_per_n(s), "baseline": baseline_compliance_um_per_n(s)},
        "loss": {"y": s.ring_loss_factor, "stack": s.stack_loss_factor},
        "power": {"y": power_mean_mw(s)},
        "stiffness": {"y": ring_stiffness_n_per_um(s), "stack": stack_stiffness_n_per_um(s)},
    }
