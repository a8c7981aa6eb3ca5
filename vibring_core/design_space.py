"""The design space in one call: :func:`sweep` (an outer product of axes) and :func:`sample`
(paired columns), both returning a :class:`Sweep` of metric arrays.

Every metric equals ``compute_spectra(Design(...)).summary`` of the same design (exact peaks,
to rounding), and every status equals ``design_checks``'s: the report's circuit runs on the
batched path of :mod:`vibring_core.batch` (a few µs a design), the other circuits with rule or
manual tuning on that of :mod:`vibring_core.batch_circuits` (tens of µs); optimal tuning (a
search per design) runs design by design through the same API. Work is done in chunks, so
memory stays bounded for any size.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field

import numpy as np

from .batch import METRICS, batch_peak_ft, batch_summary
from .batch_circuits import BATCHED_TUNINGS, SUB_CHUNK, batch_circuit_summary
from .checks import STATUS_CODES, VERDICT_CODES, batch_statuses, batch_verdict, design_checks
from .design import Design, is_choice, negative_capacitance_limit_of
from .study import compute_spectra, peak_stack_force, ring_loss_factor_at
from .validation import format_range

#: Designs evaluated together (bounds the memory: ~1 kB a design on the batched path).
CHUNK = 16_384
#: Most designs one :func:`sweep` or :func:`sample` evaluates: its result holds ~40 metric
#: arrays of this length (1e6 designs: 485 MB peak, 24 s on this machine, the CLI's CSV
#: 283 MB). More is refused up front with the size asked for, never a MemoryError.
MAX_DESIGNS = 1_000_000


def check_design_count(n: int, what: str = "sweep") -> None:
    """Refuse ``n`` designs beyond :data:`MAX_DESIGNS` (``ValueError`` naming both)."""
    if n > MAX_DESIGNS:
        raise ValueError(f"{what}: {n:,} designs asked for; at most {MAX_DESIGNS:,} in one "
                         f"{what} (use fewer points per axis, or split it)")
#: ``Sweep.metrics`` holds each check's status as ``status_<check id>`` (:data:`~vibring_core.
#: checks.STATUS_CODES`: 0 pass, 1 warn, 2 fail, 3 info) and ``verdict`` (0 sound, 1 sound
#: with warnings, 2 not sound).
STATUS_PREFIX = "status_"
#: The peak's distance from the frequency the ring is tuned to, ``f_peak/f_n − 1`` [-] (the
#: quantity the ``frequency_shift`` check judges), a metric beside the summary's.
FREQUENCY_ERROR = "peak_ft_frequency_error"
#: Summary fields beside :data:`~vibring_core.batch.METRICS` of circuits other than the
#: report's (each where the circuit has it).
CIRCUIT_METRICS = ("shunt_resistance_ohm", "shunt_inductance_h",
                   "shunt_negative_capacitance_f", "modal_coupling", "ring_stiffness_zero_hz")


@dataclass(frozen=True)
class Sweep:
    """Metrics of many designs.

    Attributes
    ----------
    axes : dict of ndarray
        Name → 1-D values [SI], in order. For :func:`sweep` the metrics have one dimension per
        axis; for :func:`sample` every axis is a column of the one dimension ``sample``.
    metrics : dict of ndarray
        Every numeric field of :class:`~vibring_core.study.Summary` under its name (NaN where
        the one-design summary gives ``None``: an unbounded baseline, no capacitance),
        :data:`FREQUENCY_ERROR`, ``verdict`` and ``status_<check id>`` as small integers
        (:data:`STATUS_PREFIX`).
    base : dict
        Every other input, from the design given.
    paired : bool
        True for :func:`sample`.
    """

    axes: dict
    metrics: dict
    base: dict
    paired: bool = False
    evaluated_in_batch: int = field(default=0, compare=False)

    @property
    def shape(self) -> tuple[int, ...]:
        return next(iter(self.metrics.values())).shape

    @property
    def dims(self) -> tuple[str, ...]:
        return ("sample",) if self.paired else tuple(self.axes)

    def columns(self) -> dict[str, np.ndarray]:
        """One row per design: the axes' values and every metric, flattened alike."""
        if self.paired:
            cols = {name: np.asarray(v) for name, v in self.axes.items()}
        else:
            grids = np.meshgrid(*self.axes.values(), indexing="ij")
            cols = {name: g.ravel() for name, g in zip(self.axes, grids)}
        cols.update({name: np.asarray(v).ravel() for name, v in self.metrics.items()})
        return cols

    def to_csv(self, path) -> None:
        """Write one row per design (axes, then metrics; an empty cell where a metric is
        NaN), headed by ``#`` lines with the other inputs. ``path``: a file name or an open
        text file."""
        if hasattr(path, "write"):
            self._write_csv(path)
            return
        with open(path, "w", newline="", encoding="utf-8") as fh:
            self._write_csv(fh)

    def _write_csv(self, fh) -> None:
        cols = self.columns()
        for name, value in self.base.items():
            if name not in self.axes:
                fh.write(f"# {name} = {value}\n")
        fh.write(f"# {STATUS_PREFIX}<check>: {STATUS_LEGEND}; verdict: {VERDICT_LEGEND}\n")
        try:  # pandas (Panel's dependency) writes a million rows in seconds
            import pandas as pd
        except ImportError:
            pd = None
        if pd is not None:
            pd.DataFrame(cols).to_csv(fh, index=False, na_rep="", lineterminator="\n")
            return
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(cols)
        for row in zip(*cols.values()):
            writer.writerow("" if isinstance(v, float) and math.isnan(v) else repr(v)
                            if isinstance(v, float) else v for v in (x.item() for x in row))

    def to_xarray(self):
        """An ``xarray.Dataset``: dims named after the axes (or ``sample``), one variable per
        metric, the other inputs as attributes. Needs xarray (``pip install vibring[batch]``)."""
        try:
            import xarray as xr
        except ImportError:
            raise ImportError("Sweep.to_xarray needs xarray: pip install 'vibring[batch]'"
                              ) from None
        if self.paired:
            coords = {name: ("sample", v, _input_attrs(name)) for name, v in self.axes.items()}
        else:
            coords = {name: (name, v, _input_attrs(name)) for name, v in self.axes.items()}
        data = {name: (self.dims, v, metric_attrs(name)) for name, v in self.metrics.items()}
        attrs = {k: ("none" if v is None else v) for k, v in self.base.items()
                 if k not in self.axes}
        attrs["Conventions"] = "CF-1.10"
        attrs["title"] = "vibring design-space sweep (NASA Seedling Phase 1 vibration ring)"
        return xr.Dataset(data, coords=coords, attrs=attrs)


#: The status and verdict codes, as a CSV's legend line and as CF flag attributes.
STATUS_LEGEND = "0 pass, 1 warn, 2 fail, 3 info"
VERDICT_LEGEND = "0 sound, 1 sound with warnings, 2 not sound"
#: A metric's unit by its name's ending (SI, UDUNITS spelling; "1" for a ratio).
_UNIT_ENDINGS = (("_db", "dB"), ("_hz", "Hz"), ("_w", "W"), ("_v", "V"), ("_n", "N"),
                 ("_f", "F"), ("_h", "H"), ("_ohm", "ohm"))


def metric_attrs(name: str) -> dict:
    """CF attributes of a sweep's metric: ``long_name`` and ``units``, and for a status or
    the verdict ``flag_values``/``flag_meanings`` instead of units."""
    if name.startswith(STATUS_PREFIX):
        check = name[len(STATUS_PREFIX):]
        return {"long_name": f"status of the {check.replace('_', ' ')} check",
                "flag_values": np.array([0, 1, 2, 3], dtype=np.int8),
                "flag_meanings": "pass warn fail info"}
    if name == "verdict":
        return {"long_name": "verdict of every check",
                "flag_values": np.array([0, 1, 2], dtype=np.int8),
                "flag_meanings": "sound sound_with_warnings not_sound"}
    if name == FREQUENCY_ERROR:
        return {"long_name": "FT peak frequency error against the target beta*f_nb",
                "units": "1"}
    unit = next((u for end, u in _UNIT_ENDINGS if name.endswith(end)), "1")
    return {"long_name": name.replace("_", " "), "units": unit}


def _input_attrs(name: str) -> dict:
    p = Design.param[name] if name in Design.param else None
    spec = getattr(p, "spec", None)
    if spec is None:
        return {"long_name": name.replace("_", " ")}
    # ASCII: netCDF-3 (scipy's engine) takes no other attribute text.
    unit = ("1" if spec.unit in ("-", "") else
            spec.unit.replace("Ω", "ohm").replace("²", "2").replace("µ", "u"))
    return {"long_name": f"{p.label} ({name})", "units": unit}


def _axis(design_class, name: str, values) -> np.ndarray:
    params = design_class.input_parameters()
    if name not in params:
        raise ValueError(f"{name} is not a design input; give one of {', '.join(params)}")
    p = params[name]
    if is_choice(p):
        raise ValueError(f"{name} is a choice, not a number; sweep numeric inputs only")
    arr = np.atleast_1d(np.asarray(values, dtype=float))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a 1-D array of at least one value; got shape "
                         f"{arr.shape}")
    low, high = p.bounds
    ok = np.isfinite(arr) & (arr >= low) & (arr <= high)
    if not ok.all():
        bad = arr[~ok][0]
        raise ValueError(f"{name} must be in {format_range(low, high, p.inclusive_bounds)}; "
                         f"got {bad:g}")
    if isinstance(p.default, int) and not isinstance(p.default, bool):
        if not np.all(arr == np.round(arr)):
            raise ValueError(f"{name} must be integers; got {arr[arr != np.round(arr)][0]:g}")
    return arr


def sweep(design: Design, progress=None, scheduler: str | None = None, **axes) -> Sweep:
    """Every combination of the axes (an outer product), the other inputs from ``design``.

    ``sweep(Design(eta_b=0.01), kappa=np.linspace(0.3, 0.95, 100), alpha=np.linspace(0, 0.6,
    100))`` gives metrics of shape ``(100, 100)``. ``progress(done, total)`` is called after each
    chunk of :data:`CHUNK` designs. ``scheduler`` (an address, ``tcp://host:8786``) runs the
    chunks on an existing ``dask.distributed`` cluster; the result is identical.

    Raises
    ------
    ValueError
        An unknown or non-numeric input, a value out of its range (named, with the range and
        the value), or a combination the design refuses (``f_min >= f_max``, ...).
    """
    cls = type(design)
    arrays = {name: _axis(cls, name, values) for name, values in axes.items()}
    if not arrays:
        raise ValueError("sweep needs at least one axis, e.g. kappa=np.linspace(0.3, 0.95, 66)")
    shape = tuple(a.size for a in arrays.values())
    check_design_count(math.prod(shape), "sweep")
    grids = np.meshgrid(*arrays.values(), indexing="ij") if arrays else []
    columns = {name: g.ravel() for name, g in zip(arrays, grids)}
    metrics, batched = _evaluate(design, columns, progress, scheduler)
    return Sweep(arrays, {k: v.reshape(shape) for k, v in metrics.items()},
                 design.inputs(), False, batched)


def sample(design: Design, progress=None, scheduler: str | None = None, **columns) -> Sweep:
    """Designs given as paired columns of equal length (Monte Carlo rows, an optimiser's
    population), the other inputs from ``design``."""
    arrays = _columns(design, columns)
    metrics, batched = _evaluate(design, arrays, progress, scheduler)
    return Sweep(arrays, metrics, design.inputs(), True, batched)


def _columns(design: Design, columns: dict) -> dict:
    """:func:`sample`'s columns validated: each input's values in its range, all of one
    length, at least one."""
    cls = type(design)
    arrays = {name: _axis(cls, name, values) for name, values in columns.items()}
    if not arrays:
        raise ValueError("sample needs at least one column, e.g. kappa=[0.5, 0.7]")
    sizes = {name: a.size for name, a in arrays.items()}
    check_design_count(max(sizes.values()), "sample")
    if len(set(sizes.values())) != 1:
        raise ValueError(f"sample columns must have equal lengths; got "
                         f"{', '.join(f'{k}: {v}' for k, v in sizes.items())}")
    return arrays


def sample_peak_ft(design: Design, **columns) -> np.ndarray:
    """Peak FT [dB] of the designs given as paired columns (as :func:`sample`), and nothing
    else: for the report circuit (a resistor, ``shunt_tuning="rule"``) on the batched path
    (:func:`~vibring_core.batch.batch_peak_ft`; no other metric, no checks: the sensitivity
    chart's 19 designs 3.5 → 1.1 ms), the peaks it cannot settle on the one-design path; for
    the other circuits, :func:`sample`'s."""
    base = design.inputs()
    if not _is_report_circuit(base):
        return sample(design, **columns).metrics["peak_ft_db"]
    arrays = _columns(design, columns)
    n = next(iter(arrays.values())).size
    _check_combinations(design, base, arrays, n)
    peak_db = np.empty(n)
    for start in range(0, n, CHUNK):  # in :func:`sample`'s chunks (bounded memory)
        part = {k: v[start:start + CHUNK] for k, v in arrays.items()}
        peak_db[start:start + CHUNK], _, settled = batch_peak_ft({**base, **part})
        for i in start + np.flatnonzero(~settled):
            d = design.copy(**{k: _native(design, k, v[i]) for k, v in arrays.items()})
            peak_db[i] = compute_spectra(d).summary.peak_ft_db
    return peak_db


def _is_report_circuit(base: dict) -> bool:
    """Whether the inputs ``base`` are the report's circuit (a resistor at R_L^max), the one
    :func:`~vibring_core.batch.batch_summary` computes."""
    return base["shunt"] == "resistive" and base["shunt_tuning"] == "rule"


def _check_combinations(design: Design, base: dict, columns: dict, n: int) -> None:
    def col(name):
        return np.broadcast_to(columns.get(name, base[name]), (n,))

    bad = ~(col("f_min") < col("f_max"))
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"f_min must be less than f_max in every design; got f_min="
                         f"{col('f_min')[i]:g} Hz, f_max={col('f_max')[i]:g} Hz")
    if base["shunt"] == "negative_capacitance" and base["shunt_tuning"] == "manual":
        limit = negative_capacitance_limit_of({**base, **columns})
        bad = ~(col("negative_capacitance") > limit * col("capacitance"))
        if bad.any():  # the design's own message, for the first such design
            i = int(np.argmax(bad))
            design.copy(capacitance=float(col("capacitance")[i]),
                        negative_capacitance=float(col("negative_capacitance")[i])).validate()
    bad = ~(col("radial_load_max") >= col("radial_load_nominal"))
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"radial_load_max must be at least radial_load_nominal in every "
                         f"design; got {col('radial_load_max')[i]:g} N against "
                         f"{col('radial_load_nominal')[i]:g} N")


def _evaluate(design: Design, columns: dict, progress=None, scheduler=None
              ) -> tuple[dict, int]:
    base = design.inputs()
    n = next(iter(columns.values())).size
    _check_combinations(design, base, columns, n)
    cls = type(design)
    parts = [{k: v[start:start + CHUNK] for k, v in columns.items()}
             for start in range(0, n, CHUNK)]
    sizes = [next(iter(part.values())).size for part in parts]
    if scheduler is None:
        results = []
        for i, part in enumerate(parts):
            results.append(evaluate_chunk(cls, base, part))
            if progress is not None:
                progress(sum(sizes[:i + 1]), n)
    else:
        results = _on_cluster(scheduler, cls, base, parts, sizes, n, progress)
    out = {k: np.concatenate([r[0][k] for r in results]) for k in results[0][0]}
    return out, sum(r[1] for r in results)


def _on_cluster(scheduler: str, cls, base: dict, parts: list, sizes: list, n: int, progress):
    """The chunks on an existing ``dask.distributed`` cluster (the same chunks as in this
    process, so the result is identical)."""
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise ImportError("a scheduler needs dask.distributed: pip install 'vibring[batch]'"
                          ) from None
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise ValueError(f"scheduler {scheduler!r} cannot be reached: {exc}") from None
    try:
        futures = client.map(evaluate_chunk, [cls] * len(parts), [base] * len(parts), parts,
                             pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        done = 0
        for future in as_completed(futures):
            done += sizes[index[future.key]]
            if progress is not None:
                progress(done, n)
        return client.gather(futures)
    finally:
        client.close()


def evaluate_chunk(design_class, base: dict, part: dict) -> tuple[dict, int]:
    """Metrics of one chunk of designs (``part``: input → values) on ``base``; returns the
    metrics and how many went through the batched path. Runs here or on a dask worker."""
    design = design_class(**base)
    n = next(iter(part.values())).size
    report = _is_report_circuit(base)
    if not report and base["shunt_tuning"] not in BATCHED_TUNINGS:
        return _one_by_one(design, part, n), 0
    if report:
        chunk = _batched(design, base, part, batch_summary)
    else:  # a few 512-point rows per design: in sub-chunks
        pieces = [_batched(design, base, {k: v[i:i + SUB_CHUNK] for k, v in part.items()},
                           batch_circuit_summary) for i in range(0, n, SUB_CHUNK)]
        chunk = {k: np.concatenate([piece[k] for piece in pieces]) for k in pieces[0]}
    return chunk, n


def _batched(design: Design, base: dict, part: dict, summary) -> dict:
    values = {**base, **part}
    m, settled = summary(values)
    if not settled.all():
        _settle(design, part, m, np.flatnonzero(~settled))
    statuses = batch_statuses(values, m)
    extra = [k for k in CIRCUIT_METRICS if k in m]
    chunk = {name: np.asarray(m[name]) for name in (*METRICS, *extra)}
    chunk[FREQUENCY_ERROR] = m["peak_ft_frequency_hz"] / m["f_n_target_hz"] - 1.0
    chunk.update({STATUS_PREFIX + k: v for k, v in statuses.items()})
    chunk["verdict"] = batch_verdict(statuses)
    return chunk


def _settle(design: Design, part: dict, m: dict, where: np.ndarray) -> None:
    """The designs the batched Newton left to the one-design path."""
    for i in where:
        d = design.copy(**{k: _native(design, k, v[i]) for k, v in part.items()})
        s = compute_spectra(d)
        for name, value in s.summary.to_dict().items():
            if name in m:
                m[name][i] = np.nan if value is None else value
        m["peak_stack_force_n"][i] = peak_stack_force(s)[1]
        m["ring_loss_factor_at_peak_ft"][i] = ring_loss_factor_at(
            s, s.summary.peak_ft_frequency_hz)


def _one_by_one(design: Design, columns: dict, n: int) -> dict:
    out: dict[str, np.ndarray] = {}
    for i in range(n):
        d = design.copy(**{k: _native(design, k, v[i]) for k, v in columns.items()})
        s = compute_spectra(d)
        checks = design_checks(d, s)
        row = {name: (np.nan if value is None else value)
               for name, value in s.summary.to_dict().items()}
        row = {name: row.get(name, np.nan) for name in METRICS} | {
            k: v for k, v in row.items() if k not in METRICS}
        row[FREQUENCY_ERROR] = (s.summary.peak_ft_frequency_hz / s.derived.f_n_target_hz
                                - 1.0)
        row.update({STATUS_PREFIX + c.id: STATUS_CODES[c.status] for c in checks})
        statuses = {c.status for c in checks}
        row["verdict"] = VERDICT_CODES["not sound" if "fail" in statuses else
                                       "sound with warnings" if "warn" in statuses else "sound"]
        for k, v in row.items():
            if k not in out:
                out[k] = np.full(n, np.nan if isinstance(v, float) else 0,
                                 dtype=float if isinstance(v, float) else np.int8)
            out[k][i] = v
    return out


def _native(design: Design, name: str, value):
    p = type(design).param[name]
    return int(value) if isinstance(p.default, int) and not isinstance(p.default, bool) \
        else float(value)


def free_box(design: Design, free, bounds: dict | None = None) -> list[tuple[float, float]]:
    """``(low, high)`` [SI] of each free input: ``bounds``' or its slider range (its
    ``softbounds``), inside its declared range. The optimiser's, the front's and the robust
    search's box.

    Raises
    ------
    ValueError
        A free input that is not a numeric design input, or bounds outside its range.
    """
    params = type(design).input_parameters()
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
    return box
