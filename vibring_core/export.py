"""Serialisation of results: the JSON and CSV formats of the CLI and of the explorer's downloads.

SI units throughout; complex arrays as ``{"re": [...], "im": [...]}``. Output never holds NaN
or infinity. The unbounded values the model has, the undamped baseline (``η_b = 0``) exactly
at ``f = f_n,b`` and a loss factor where its real stiffness is exactly zero
(:func:`~vibring_core.study.loss_factor`), are written as ``null`` in JSON and as an empty
field in CSV; any other non-finite number makes :func:`spectra_json` and :func:`spectra_csv`
raise ``ValueError``.
"""

from __future__ import annotations

import io
import json

import numpy as np

from .checks import DERATING_NOTE, Check, verdict
from .study import Spectra
from .units import SI, UnitSystem

#: (key in the output, attribute of Spectra, unit), in output order.
COMPLEX_SERIES = (
    ("force_transmissibility", "force_transmissibility", "-"),
    ("baseline_force_transmissibility", "baseline_force_transmissibility", "-"),
    ("dynamic_compliance_m_per_n", "dynamic_compliance", "m/N"),
    ("baseline_dynamic_compliance_m_per_n", "baseline_dynamic_compliance", "m/N"),
    ("stack_stiffness_n_per_m", "stack_stiffness", "N/m"),
    ("ring_stiffness_n_per_m", "ring_stiffness", "N/m"),
    ("stack_force_n", "stack_force", "N"),
    ("stack_voltage_v", "stack_voltage", "V"),
)
REAL_SERIES = (
    ("stack_loss_factor", "stack_loss_factor", "-"),
    ("ring_loss_factor", "ring_loss_factor", "-"),
    ("power_mean_w", "power_mean", "W"),
    ("power_peak_w", "power_peak", "W"),
)


#: Series that may be unbounded (``inf``): the undamped baseline at its resonance, a loss
#: factor where its real stiffness is exactly zero.
UNBOUNDED_OK = {"baseline_force_transmissibility", "baseline_dynamic_compliance",
                "stack_loss_factor", "ring_loss_factor"}


def _as_list(values: np.ndarray, attr: str) -> list:
    if np.all(np.isfinite(values)):
        return values.tolist()
    if attr not in UNBOUNDED_OK or np.any(np.isnan(values)):
        raise ValueError(f"{attr} holds a non-finite number (NaN or infinity); the design is "
                         "outside the range the model can evaluate")
    return [v if np.isfinite(v) else None for v in values.tolist()]


def spectra_dict(spectra: Spectra) -> dict:
    """The result as plain Python data (lists and floats), in the CLI's JSON layout."""
    out = {"inputs": dict(spectra.inputs), "frequency_hz": spectra.frequency_hz.tolist()}
    for key, attr, _ in COMPLEX_SERIES:
        values = getattr(spectra, attr)
        if values is not None:
            out[key] = {"re": _as_list(values.real, attr), "im": _as_list(values.imag, attr)}
    for key, attr, _ in REAL_SERIES:
        out[key] = _as_list(getattr(spectra, attr), attr)
    out["derived"] = spectra.derived.to_dict()
    out["summary"] = spectra.summary.to_dict()
    if spectra.ring is not None:  # the hardware evaluated: a ring file (vibring --ring)
        out["ring"] = spectra.ring.to_dict()
        out["driveline"] = spectra.driveline.to_dict()
        out["reference_hz"] = float(spectra.tuning.f_n)
    return out


def _dumps(data, indent) -> str:
    try:
        return json.dumps(data, indent=indent, allow_nan=False, ensure_ascii=False)
    except ValueError:
        raise ValueError("the result holds a non-finite number (NaN or infinity); the design "
                         "is outside the range the model can evaluate") from None


def spectra_json(spectra: Spectra, indent: int | None = None) -> str:
    """JSON text of :func:`spectra_dict`; raises ``ValueError`` rather than emit NaN/inf."""
    return _dumps(spectra_dict(spectra), indent)


def checks_json(checks: list[Check], indent: int | None = 2) -> str:
    """``{"verdict": ..., "checks": [...]}`` as JSON text (see :func:`~vibring_core.checks.verdict`)."""
    return _dumps({"verdict": verdict(checks), "checks": [c.to_dict() for c in checks]}, indent)


def csv_columns(spectra: Spectra) -> list[tuple[str, np.ndarray]]:
    """``(header, values)`` of each CSV column; headers read ``name [unit]``."""
    cols = [("frequency_hz [Hz]", spectra.frequency_hz)]
    for key, attr, unit in COMPLEX_SERIES:
        values = getattr(spectra, attr)
        if values is not None:
            cols.append((f"{key}_re [{unit}]", values.real))
            cols.append((f"{key}_im [{unit}]", values.imag))
    for key, attr, unit in REAL_SERIES:
        cols.append((f"{key} [{unit}]", getattr(spectra, attr)))
    return cols


def spectra_csv(spectra: Spectra) -> str:
    """One row per frequency, a header naming each column and its unit."""
    cols = csv_columns(spectra)
    for (_, values), attr in zip(cols, _csv_attributes(spectra)):
        if not np.all(np.isfinite(values)):
            _as_list(values, attr)  # raises unless this is the unbounded baseline
    table = np.column_stack([np.ravel(v) for _, v in cols])
    buf = io.StringIO()
    buf.write(",".join(h for h, _ in cols) + "\n")
    if np.all(np.isfinite(table)):
        np.savetxt(buf, table, delimiter=",", fmt="%.17g")
    else:  # unbounded baseline samples become empty fields
        for row in table:
            buf.write(",".join(f"{v:.17g}" if np.isfinite(v) else "" for v in row) + "\n")
    return buf.getvalue()


def _csv_attributes(spectra: Spectra) -> list[str]:
    """The Spectra attribute of each CSV column, in the order of :func:`csv_columns`."""
    out = ["frequency_hz"]
    for _, attr, _ in COMPLEX_SERIES:
        if getattr(spectra, attr) is not None:
            out += [attr, attr]
    return out + [attr for _, attr, _ in REAL_SERIES]


def checks_text(checks: list[Check], units: UnitSystem = SI) -> str:
    """A readable fixed-width table of the checks: value, limit and margin (how far inside its
    limit, negative past it) in the unit column's unit, ``units``' (SI by default; the
    messages quote the ratings as the core states them)."""
    lines = [f"verdict: {verdict(checks)}",
             f"{'status':<6}  {'check':<26}  {'value':>12}  {'limit':>10}  {'margin':>10}  "
             f"{'unit':<5}  message"]
    for c in checks:
        size = units.size(c.unit)
        value = ("unbounded" if c.unbounded else "" if c.value is None
                 else f"{c.value / size:.4g}")
        limit = "" if c.limit is None else f"{c.limit / size:.4g}"
        margin = ("unbounded" if c.unbounded else "" if c.margin is None
                  else f"{c.margin / size:+.4g}")
        lines.append(f"{c.status.upper():<6}  {c.id:<26}  {value:>12}  {limit:>10}  "
                     f"{margin:>10}  {units.unit(c.unit):<5}  {c.message_in(units)}")
    if any("derated" in c.message for c in checks):
        lines.append(DERATING_NOTE)
    return "\n".join(lines) + "\n"
