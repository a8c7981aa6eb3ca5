"""What the design map shows (its two axes, their ranges and the metric) and its numbers, with
no widgets: validation, link keys and the grid computed on the batched core.

The map is :func:`vibring_core.sweep` over two design inputs, every other input from the
current design. Values here are SI, as in the core, and so are a link's; the page's
:class:`~vibring_core.units.UnitSystem` turns them into the units on screen.
"""

from __future__ import annotations

import collections
import math
import threading
from dataclasses import dataclass

import numpy as np
import param

from vibring_core.design import Design, is_choice
from vibring_core.design_space import FREQUENCY_ERROR, sweep

from vibring_core.links import link_text, parse_number, parse_quantity, quoted
from vibring_core.units import ENGINEERING, FRACTION, SI, UnitSystem

#: Inputs a map axis can be: the sliders and any input that declares a map range
#: (``Spec.map_range``: the stack capacitance).
AXES = tuple(n for n, p in Design.input_parameters().items()
             if not is_choice(p) and (p.spec.control == "slider"
                                      or p.spec.map_range is not None))
#: Metric → (label, SI unit; ``FRACTION`` for a fraction, ``""`` for the verdict's words).
METRICS = {
    "peak_ft_db": ("Peak FT", "dB"),
    "ft_reduction_db": ("FT reduction", "dB"),
    FREQUENCY_ERROR: ("Peak-frequency error f_peak/f_n − 1", FRACTION),
    "peak_ring_loss_factor": ("Peak ring loss factor η_vr", "-"),
    "peak_power_mean_w": ("Peak mean power P_mean", "W"),
    "peak_stack_voltage_v": ("Peak stack voltage", "V"),
    "verdict": ("Verdict", ""),
}


def metric_unit(metric: str, units: UnitSystem = ENGINEERING) -> tuple[str, float]:
    """A metric's shown unit in ``units`` and the SI value of one: ``("mW", 1e-3)``,
    ``("%", 0.01)`` for the frequency error in engineering units; an objective that is no
    map metric (the optimiser's) ``("", 1.0)``."""
    _, unit = METRICS.get(metric, (metric, ""))
    return (units.unit(unit), units.size(unit)) if unit else ("", 1.0)
#: What a verdict code means on the map (:data:`vibring_core.checks.VERDICT_CODES`).
VERDICT_LABELS = ("sound", "sound with warnings", "not sound")
#: Cells a side: the report's circuit (a few µs a design on the batched path); other circuits
#: by rule or by hand (batched too, ~0.1 ms a design: 48×48 in ~0.3 s on a worker thread);
#: optimally tuned, design by design (a search each, ~30 ms).
RESOLUTION = 64
RESOLUTION_CIRCUITS = {"rule": 48, "manual": 48, "optimal": 8}
#: Link keys of the map's settings.
KEYS = {"x": "map_x", "y": "map_y", "metric": "map_metric", "x_range": "map_xr",
        "y_range": "map_yr"}
#: ``map=off`` in a link hides the map (a demo without it, the benchmark's comparison).
SHOWN_KEY = "map"


def axis_label(name: str, units: UnitSystem = ENGINEERING) -> str:
    """``κ [-]``, ``k_b [N/µm]``: the input's symbol and its unit in ``units``."""
    spec = Design.param[name].spec
    return f"{spec.symbol} [{spec.unit_in(units)}]"


def metric_label(metric: str, units: UnitSystem = ENGINEERING) -> str:
    """``Peak mean power P_mean [mW]``: a metric's label and its unit in ``units``."""
    label = METRICS[metric][0]
    unit = metric_unit(metric, units)[0]
    return f"{label} [{unit}]" if unit else label


def default_range(name: str) -> tuple[float, float]:
    """An axis' default range [SI]: its declared ``Spec.map_range`` (the capacitance:
    0.1-5 µF), else its slider's."""
    p = Design.param[name]
    low, high = p.spec.map_range or p.softbounds
    return (float(low), float(high))


def range_text(name: str, values: tuple[float, float],
               units: UnitSystem = ENGINEERING) -> str:
    """A range in ``units``, ``0.05:0.99`` (as the CLI's ``START:STOP``)."""
    factor = Design.param[name].spec.size_in(units)
    return ":".join(f"{v / factor:.6g}" for v in values)


def parse_range(name: str, text: str, units: UnitSystem = ENGINEERING) -> tuple[float, float]:
    """``"0.3:0.95"`` (plain numbers in ``units``, or each with a unit of its input:
    ``0.1uF:5uF``) → SI ``(low, high)`` inside the input's bounds.

    Raises
    ------
    ValueError
        Not two numbers ``LOW:HIGH`` with ``LOW < HIGH`` inside the input's range.
    """
    p = Design.param[name]
    parts = str(text).split(":")
    if len(parts) != 2:
        raise ValueError(f"map range of {name} must be LOW:HIGH (e.g. "
                         f"{range_text(name, default_range(name), units)}); got "
                         f"{quoted(str(text))}")
    factor = p.spec.size_in(units)

    def value(part: str) -> float:
        try:
            return float(f"{parse_number(part) * factor:.15g}")
        except ValueError:
            return parse_quantity(part, p)  # with a unit of its own, or says why not

    try:
        low, high = (value(part) for part in parts)
    except ValueError as exc:
        raise ValueError(f"map range of {name}: {exc}") from None
    bound_lo, bound_hi = p.bounds
    if not (math.isfinite(low) and math.isfinite(high) and bound_lo <= low < high <= bound_hi):
        raise ValueError(f"map range of {name} must lie in [{bound_lo / factor:g}, "
                         f"{bound_hi / factor:g}] {p.spec.unit_in(units)} with LOW < HIGH; "
                         f"got {quoted(str(text))}")
    return (low, high)


class MapSettings(param.Parameterized):
    """The map's axes, ranges [SI] and metric."""

    x = param.Selector(default="kappa", objects=list(AXES))
    y = param.Selector(default="alpha", objects=list(AXES))
    metric = param.Selector(default="peak_ft_db", objects=list(METRICS))
    x_range = param.NumericTuple(default=default_range("kappa"), length=2)
    y_range = param.NumericTuple(default=default_range("alpha"), length=2)
    shown = param.Boolean(default=True)

    #: The unit system a typed range is read in (the page's); links are SI.
    units = ENGINEERING

    def key(self) -> tuple:
        """The settings a map depends on (the first part of :func:`map_key`)."""
        return (self.x, self.y, self.metric, tuple(self.x_range), tuple(self.y_range))

    def change(self, **values) -> dict[str, str]:
        """Apply the valid ones of ``x``, ``y`` (names), ``metric``, ``x_range``, ``y_range``
        (``LOW:HIGH`` text in :attr:`units`, or SI tuples); returns name → message for the
        others. A new axis gets its default range unless one is given with it."""
        errors: dict[str, str] = {}
        update: dict = {}
        for axis in ("x", "y"):
            if axis in values:
                name = str(values[axis])
                if name not in AXES:
                    errors[axis] = (f"map {axis} axis must be one of {', '.join(AXES)}; got "
                                    f"{quoted(name)}")
                elif name != getattr(self, axis):
                    update[axis] = name
                    update[f"{axis}_range"] = default_range(name)
        x, y = update.get("x", self.x), update.get("y", self.y)
        if x == y:
            errors["y" if "y" in update else "x"] = (
                f"the map's x and y axes must differ; got {x} for both")
            update = {k: v for k, v in update.items() if k not in ("x", "y", "x_range",
                                                                   "y_range")}
            x, y = self.x, self.y
        if "metric" in values:
            metric = str(values["metric"])
            if metric in METRICS:
                update["metric"] = metric
            else:
                errors["metric"] = (f"map metric must be one of {', '.join(METRICS)}; got "
                                    f"{quoted(metric)}")
        for axis, name in (("x", x), ("y", y)):
            text = values.get(f"{axis}_range")
            if text is None:
                continue
            try:
                update[f"{axis}_range"] = (parse_range(name, text, self.units)
                                           if isinstance(text, str) else _si_range(name, text))
            except ValueError as exc:
                errors[f"{axis}_range"] = str(exc)
        if update:
            self.param.update(**update)
        return errors

    def query(self) -> dict[str, str]:
        """Link values of the settings that differ from the defaults (ranges in SI, as every
        value of a link)."""
        out = {}
        for name in ("x", "y", "metric"):
            if getattr(self, name) != self.param[name].default:
                out[KEYS[name]] = getattr(self, name)
        for axis in ("x", "y"):
            name = getattr(self, axis)
            if tuple(getattr(self, f"{axis}_range")) != default_range(name):
                out[KEYS[f"{axis}_range"]] = range_text(name, getattr(self, f"{axis}_range"),
                                                        SI)
        if not self.shown:
            out[SHOWN_KEY] = "off"
        return out

    def from_query(self, args: dict) -> dict[str, str]:
        """Apply a link's map keys (``str``/``bytes`` or lists, the last counting); returns
        the messages of the values refused (the defaults kept)."""
        values = {}
        for name, key in KEYS.items():
            if key in args:
                values[name] = link_text(args[key])
        units, self.units = self.units, SI  # a link's ranges are SI
        try:
            errors = self.change(**values)
        finally:
            self.units = units
        out = {k: f"Link value {KEYS[k]}: {msg}; kept the default." for k, msg in
               errors.items()}
        if SHOWN_KEY in args:
            text = link_text(args[SHOWN_KEY])
            if text in ("on", "off"):
                self.shown = text == "on"
            else:
                out["shown"] = (f"Link value {SHOWN_KEY} must be on or off; got "
                                f"{quoted(text)}; kept the default.")
        return out


def _si_range(name: str, values) -> tuple[float, float]:
    low, high = (float(v) for v in values)
    bound_lo, bound_hi = Design.param[name].bounds
    if not (math.isfinite(low) and math.isfinite(high) and bound_lo <= low < high <= bound_hi):
        raise ValueError(f"map range of {name} must lie in [{bound_lo:g}, {bound_hi:g}] "
                         f"{Design.param[name].spec.unit} with low < high; got {values!r}")
    return (low, high)


@dataclass(frozen=True)
class MapData:
    """One map: cell centres [SI] along each axis, the metric [SI] (NaN where it
    is not defined), the verdict and whether any check fails or warns, per cell
    (shape ``(len(y), len(x))``, rows along y as an image), and a note for the caption."""

    x: np.ndarray
    y: np.ndarray
    values: np.ndarray
    verdict: np.ndarray
    metric: str
    note: str
    batched: bool
    #: Why each cell is not sound (:func:`why_codes`): −1 sound, ``k`` check ``k`` of
    #: :attr:`checks` fails, ``WARN_CODE + k`` it warns.
    why: np.ndarray | None = None
    checks: tuple = ()


#: A warning's code offset in :attr:`MapData.why`.
WARN_CODE = 100


def why_codes(metrics: dict, shape_t: bool = True) -> tuple[np.ndarray, tuple]:
    """Per cell, the first check that fails, else the first that warns (codes of
    :attr:`MapData.why`), and the check ids in code order."""
    from vibring_core.design_space import STATUS_PREFIX

    ids = tuple(k[len(STATUS_PREFIX):] for k in metrics if k.startswith(STATUS_PREFIX))
    statuses = [np.asarray(metrics[STATUS_PREFIX + c]) for c in ids]
    why = np.full(statuses[0].shape, -1, dtype=np.int16)
    for k in reversed(range(len(ids))):  # the first check in order wins
        why = np.where(statuses[k] == 1, WARN_CODE + k, why)
    failed = np.zeros(statuses[0].shape, dtype=bool)
    fail_code = np.full(statuses[0].shape, -1, dtype=np.int16)
    for k in reversed(range(len(ids))):
        fail_code = np.where(statuses[k] == 2, k, fail_code)
        failed |= statuses[k] == 2
    why = np.where(failed, fail_code, why)
    return (why.T if shape_t else why), ids


def resolution(design: Design) -> int:
    """Cells a side for ``design``: :data:`RESOLUTION` for the report's circuit, fewer for the
    others (:data:`RESOLUTION_CIRCUITS`)."""
    if is_report_circuit(design):
        return RESOLUTION
    return RESOLUTION_CIRCUITS[design.shunt_tuning]


def is_report_circuit(design: Design) -> bool:
    """A resistor at R_L^max: the map's fast path (previewed inline while the design moves)."""
    return design.shunt == "resistive" and design.shunt_tuning == "rule"


def map_axes(design: Design, settings, n: int | None = None) -> dict[str, np.ndarray]:
    """The map's two axes [SI], ``n`` cells a side (default :func:`resolution`): what
    ``vibring sweep --<x> LOW:HIGH:N --<y> LOW:HIGH:N`` sweeps."""
    n = n or resolution(design)
    return {settings.x: np.linspace(*settings.x_range, n),
            settings.y: np.linspace(*settings.y_range, n)}


def map_sweep(design: Design, settings, n: int | None = None):
    """The batched sweep behind a map (:func:`~vibring_core.design_space.sweep` over
    :func:`map_axes`): every metric and check status of every cell, for the map's download."""
    return sweep(design, **map_axes(design, settings, n))


def map_key(design: Design, settings) -> tuple:
    """What the map of ``design`` under ``settings`` depends on (but the design's class and
    the resolution): the settings (:meth:`MapSettings.key`) and the design's inputs but the
    two axes, whose values the sweep replaces."""
    axes = (settings.x, settings.y)
    return (settings.x, settings.y, settings.metric, tuple(settings.x_range),
            tuple(settings.y_range),
            tuple((k, v) for k, v in design.inputs().items() if k not in axes))


#: Maps kept by :func:`compute_map`, the process's last ones (~0.1 MB each at 64×64).
MAP_CACHE_ITEMS = 32


def compute_map(design: Design, settings: MapSettings, n: int | None = None) -> MapData:
    """The map of ``settings.metric`` over the two axes around ``design``: the same map for
    every page of the process that shows it (a link opened by a room, a preset, a design come
    back to) is computed once, the last :data:`MAP_CACHE_ITEMS` kept. The design's values of
    the two axes are not part of it (the sweep replaces them); its arrays are read-only.

    Raises
    ------
    ValueError
        A combination the design refuses over the map (e.g. ``f_min >= f_max``).
    """
    n = n or resolution(design)
    key = (type(design), map_key(design, settings), n)
    with _MAPS_LOCK:
        data = _MAPS.get(key)
        if data is not None:
            _MAPS.move_to_end(key)
            return data
    data = _compute_map(design, settings, n)  # (two pages at once may both compute it)
    for array in (data.x, data.y, data.values, data.verdict, data.why):
        if array is not None:
            array.setflags(write=False)
    with _MAPS_LOCK:
        _MAPS[key] = data
        while len(_MAPS) > MAP_CACHE_ITEMS:
            _MAPS.popitem(last=False)
    return data


# The cache of :func:`compute_map`, least recently used first, and its lock (the pages'
# maps are computed on worker threads too). By hand, not functools.lru_cache: the design
# itself is not part of the key, only its class and values but the axes.
_MAPS: collections.OrderedDict = collections.OrderedDict()
_MAPS_LOCK = threading.Lock()


def _compute_map(design: Design, settings, n: int) -> MapData:
    xs, ys = map_axes(design, settings, n).values()
    sw = sweep(design, **{settings.x: xs, settings.y: ys})
    values = np.asarray(sw.metrics[settings.metric], dtype=float).T
    verdict = np.asarray(sw.metrics["verdict"]).T
    notes = []
    if not np.isfinite(values).all():
        if settings.metric == "peak_stack_voltage_v":
            notes.append("needs the stack capacitance C")
        elif settings.metric == "ft_reduction_db":
            notes.append("blank: unbounded baseline (η_b = 0 with f_n,b in the band)")
        else:
            notes.append("blank: not defined there")
    circuit = f"{design.shunt.replace('_', ' ')}, {design.shunt_tuning}"
    if sw.evaluated_in_batch < xs.size * ys.size:
        notes.append(f"{n}×{n} designs, each tuned ({circuit})")
    elif not is_report_circuit(design):
        notes.append(f"{n}×{n} designs ({circuit})")
    else:
        notes.append(f"{n}×{n} designs")
    values = np.where(np.isfinite(values), values, np.nan)
    why, ids = why_codes(sw.metrics)
    return MapData(xs, ys, values, verdict, settings.metric, "; ".join(notes),
                   sw.evaluated_in_batch == xs.size * ys.size, why, ids)
