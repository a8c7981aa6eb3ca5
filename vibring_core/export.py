"""Serialisation of results: the JSON and CSV formats of the CLI and of the explorer's downloads.

SI units throughout; complex arrays as ``{"re": [...], "im": [...]}``. Output never holds NaN
or infinity: :func:`spectra_json` raises ``ValueError`` instead.
"""

from __future__ import annotations

import io
import json

import numpy as np

from .checks import Check
from .study import Spectra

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


def spectra_dict(spectra: Spectra) -> dict:
    """The result as plain Python data (lists and floats), in the CLI's JSON layout."""
    out = {"inputs": dict(spectra.inputs), "frequency_hz": spectra.frequency_hz.tolist()}
    for key, attr, _ in COMPLEX_SERIES:
        values = getattr(spectra, attr)
        if values is not None:
            out[key] = {"re": values.real.tolist(), "im": values.imag.tolist()}
    for key, attr, _ in REAL_SERIES:
        out[key] = getattr(spectra, attr).tolist()
    out["derived"] = spectra.derived.to_dict()
    out["summary"] = spectra.summary.to_dict()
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
    """``{"checks": [...]}`` as JSON text."""
    return _dumps({"checks": [c.to_dict() for c in checks]}, indent)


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
    table = np.column_stack([np.ravel(v) for _, v in cols])
    if not np.all(np.isfinite(table)):
        raise ValueError("the result holds a non-finite number (NaN or infinity); the design "
                         "is outside the range the model can evaluate")
    buf = io.StringIO()
    buf.write(",".join(h for h, _ in cols) + "\n")
    np.savetxt(buf, table, delimiter=",", fmt="%.17g")
    return buf.getvalue()


def checks_text(checks: list[Check]) -> str:
    """A readable fixed-width table of the checks."""
    lines = [f"{'status':<6}  {'check':<26}  {'value':>12}  {'limit':>10}  message"]
    for c in checks:
        value = "" if c.value is None else f"{c.value:.4g}"
        limit = "" if c.limit is None else f"{c.limit:.4g}"
        lines.append(f"{c.status.upper():<6}  {c.id:<26}  {value:>12}  {limit:>10}  {c.message}")
    return "\n".join(lines) + "\n"
