"""Tolerances: Monte Carlo over manufacturing and environment spreads of a built design.

The design is built once, to its nominal values (Table 10 steps 2-5 size the stack, the cage
and the circuit); each sample then perturbs what scatters in the parts and the environment,
and the built hardware answers. So a spread of the bearing stiffness does not re-tune the ring,
and a drifting capacitance meets the resistor (or R-L) chosen for the nominal one: the
robustness of the resistive shunt and the sensitivity of the resonant one show. With
``retune=True`` each unit's circuit is instead its rule's for that unit's own parts (a line
that trims every unit): with only C scattering, each unit is then the design with that C.

What each spread perturbs (relative unless given as absolute):

* ``kappa`` — the stack's own coupling factor (its short-circuit stiffness stays as built;
  with compliant links the ring sees each sample through them: κ_eff and k_sc,eff follow);
* ``capacitance`` — the stack's capacitance, against the fixed circuit (R, L, C_n);
* ``k_b`` — the bearing stiffness (the shaft mass stays); ``f_nb`` — the baseline natural
  frequency through the shaft mass (``m_s = k_b/(2π f_n,b)²``, the bearing as built);
* ``eta_b`` — the bearing loss factor; ``alpha`` — the cage stiffness (``k_cage`` scales
  with it);
* ``resistance``, ``inductance``, ``negative_capacitance`` — the circuit's parts.

A spread is ``(kind, width)`` or ``(kind, width, "absolute")`` with kind ``"normal"`` (width
= standard deviation) or ``"uniform"`` (width = half the range): a sample is
``x (1 + width·z)`` (relative) or ``x + width·z``, with ``z`` standard normal or uniform on
[−1, 1], clipped to the input's declared bounds.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .checks import STATUS_CODES, batch_statuses
from .circuit import Circuit, rule_values
from .shunt import negative_capacitance_limit
from .design import Design
from . import cage, driveline
from .study import built_ring_stiffness, compute_spectra, driveline_spectra
from .units import TWO_PI, decibels
from .validation import check_array

#: The inputs a spread may perturb (see the module's doc), in the order of their random
#: streams: declared with each input (``Spec.spread_stream``, :meth:`Design.spread_inputs`).
SPREAD_PARAMETERS = Design.spread_inputs()
KINDS = ("normal", "uniform")
PERCENTILES = (5.0, 50.0, 95.0)
#: Most builds in one call. With :data:`CHUNK_VALUES` a chunk, memory stays bounded whatever
#: ``n`` (1e6 builds on the 2001-point grid: ~0.3 GB peak, ~8 min on this machine).
MAX_BUILDS = 1_000_000
#: Builds × grid points evaluated at once: a chunk's arrays take ~16 B × this each (~20 of
#: them, ~80 MB), not the 30 GB one array of 1e6 builds × 2001 points would.
CHUNK_VALUES = 1 << 18
#: The 5/50/95 % bands across frequency are taken from the first this many builds (the
#: per-build metrics and the yield from all of them): a 5 % quantile of 4000 draws has a
#: standard error of 0.34 % points, and the rows it needs stay at 2 × 64 MB.
BAND_BUILDS = 4000


#: The per-build metrics, in the order results list them.
METRIC_ORDER = ("peak_ft_db", "peak_ft_frequency_hz", "ft_reduction_db", "peak_power_mean_w",
                "peak_power_mean_frequency_hz", "peak_ring_loss_factor", "peak_radial_force_n",
                "peak_stack_force_n", "peak_stack_voltage_v", "ring_loss_factor_at_peak_ft",
                "f_n_target_hz", "k_vr_built_n_per_m")


def chunk_rows(points: int) -> int:
    """Builds evaluated at once on a grid of ``points`` frequencies (:data:`CHUNK_VALUES`)."""
    return max(1, CHUNK_VALUES // max(1, int(points)))


@dataclass(frozen=True)
class Tolerance:
    """Result of :func:`tolerance`.

    Attributes
    ----------
    frequency_hz : ndarray
        The grid [Hz], shape ``(F,)``.
    ft_db_bands, power_mean_bands : ndarray
        5/50/95 % of ``|FT|`` [dB] and of the mean shunt power [W] at each frequency, shape
        ``(3, F)``.
    metrics : dict of ndarray
        Per sample (shape ``(n,)``): ``peak_ft_db``, ``peak_ft_frequency_hz``,
        ``peak_power_mean_w``, ``peak_ring_loss_factor``, ``peak_radial_force_n``,
        ``peak_stack_force_n``, ``peak_stack_voltage_v`` (NaN without C; the ring loss factor
        NaN where the build's real ring stiffness reaches zero: unbounded), ``ft_reduction_db``
        and ``verdict`` (0 sound, 1 with warnings, 2 not sound). Peaks are the grid's,
        refined by a parabola in log f.
    percentiles : dict
        Metric → its 5/50/95 % values.
    yield_checks : float
        Share of samples no check fails (warnings allowed).
    yield_sound : float
        Share of samples with no failed check and no warning.
    yield_target : float or None
        Share with ``peak_ft_db`` at most the target (when one is given), and no failed check.
    samples : dict of ndarray
        The sampled values of each spread input [SI].
    spreads, n, seed :
        As given.
    """

    frequency_hz: np.ndarray
    ft_db_bands: np.ndarray
    power_mean_bands: np.ndarray
    metrics: dict
    percentiles: dict
    yield_checks: float
    yield_sound: float
    yield_target: float | None
    samples: dict
    spreads: dict
    n: int
    seed: int


def input_stream(seed: int, name: str) -> np.random.Generator:
    """The random stream of one spread input: numpy's default generator seeded with
    ``(seed, the input's place in SPREAD_PARAMETERS)``, so an input's samples depend on the
    seed and the input alone, not on which other inputs spread or in what order."""
    return np.random.default_rng([int(seed), SPREAD_PARAMETERS.index(name)])


def _draw(rng, name, value, spread, n, bounds):
    if not isinstance(spread, (tuple, list)) or len(spread) not in (2, 3):
        raise ValueError(f"spreads[{name!r}] must be (kind, width) or (kind, width, "
                         f"'absolute'); got {spread!r}")
    kind, width = spread[0], spread[1]
    absolute = len(spread) == 3
    if absolute and spread[2] != "absolute":
        raise ValueError(f"spreads[{name!r}] third item must be 'absolute'; got {spread[2]!r}")
    if kind not in KINDS:
        raise ValueError(f"spreads[{name!r}] kind must be one of {', '.join(KINDS)}; got "
                         f"{kind!r}")
    if not (isinstance(width, (int, float)) and math.isfinite(width) and width >= 0.0):
        raise ValueError(f"spreads[{name!r}] width must be a number in [0, inf); got "
                         f"{width!r}")
    z = rng.standard_normal(n) if kind == "normal" else rng.uniform(-1.0, 1.0, n)
    drawn = value + width * z if absolute else value * (1.0 + width * z)
    low, high = bounds
    return np.clip(drawn, low, high)


def tolerance(design: Design, spreads: dict, n: int = 1000, seed: int = 0,
              frequency_hz=None, target_peak_ft_db: float | None = None,
              progress=None, builds: dict | None = None, retune: bool = False) -> Tolerance:
    """Monte Carlo of the built ``design`` under ``spreads`` (see the module's doc).

    Parameters
    ----------
    design : Design
        The nominal design.
    spreads : dict
        Input name (one of :data:`SPREAD_PARAMETERS`) → ``(kind, width[, "absolute"])``.
    n : int
        Samples, in [1, :data:`MAX_BUILDS`]; evaluated in chunks of :func:`chunk_rows` builds
        (bounded memory); the frequency bands from the first :data:`BAND_BUILDS`.
    seed : int
        Seed of the samples: the same seed, the same samples; each input has a stream of its
        own (:func:`input_stream`), so the order of ``spreads`` changes nothing.
    frequency_hz : array_like, optional
        Grid [Hz]; default the design's.
    target_peak_ft_db : float, optional
        A peak-FT target [dB] for :attr:`Tolerance.yield_target`.
    progress : callable, optional
        ``progress(done, n)`` after each chunk of builds.
    builds : dict, optional
        Explicit builds instead of random draws: input (of :data:`SPREAD_PARAMETERS`) → its
        value in each build [SI], arrays of one length ``n`` (``spreads`` then empty); the
        as-built sensitivity (each part moved alone) uses it.
    retune : bool, default False
        Re-tune the circuit per unit: each build's circuit values are its rule's for that
        build's own stack, cage and capacitance (a production line that trims every unit),
        instead of the values fixed as built. Needs rule tuning; the circuit's parts cannot
        spread then.

    Raises
    ------
    ValueError
        An unknown input, a malformed spread, ``n`` out of range, or a capacitance or circuit
        value spread on a design without it.
    """
    if (isinstance(n, bool) or not isinstance(n, (int, np.integer))
            or not 1 <= n <= MAX_BUILDS):
        raise ValueError(f"n must be an integer in [1, {MAX_BUILDS}]; got {n!r}")
    if not isinstance(spreads, dict):
        raise ValueError(f"spreads must be a dict of name → (kind, width); got {spreads!r}")
    p = design.validate()
    nominal = compute_spectra(design, frequency_hz)
    t0, f = nominal.tuning, nominal.frequency_hz
    circuit = nominal.circuit
    capacitance = p["capacitance"]
    if circuit is None and capacitance is not None:  # the report's resistor, as a part
        circuit = Circuit("resistive", "rule", float(nominal.derived.r_l_ohm))
    samples = {}
    if builds:
        if spreads:
            raise ValueError("give spreads or builds, not both")
        for name, values in builds.items():
            if name not in SPREAD_PARAMETERS:
                raise ValueError(f"builds: {name} is not a part; give one of "
                                 f"{', '.join(SPREAD_PARAMETERS)}")
            low, high = Design.param[name].bounds
            samples[name] = check_array(f"builds[{name!r}]", values, low, high, (True, True))
        sizes = {v.shape for v in samples.values()}
        if len(sizes) != 1 or len(next(iter(sizes))) != 1:
            raise ValueError("builds: every input needs one row of values of the same length")
        n = next(iter(samples.values())).size
        if n > MAX_BUILDS:
            raise ValueError(f"builds: at most {MAX_BUILDS} builds; got {n}")
        for name in samples:
            if name in ("resistance", "inductance", "negative_capacitance", "capacitance") and (
                    capacitance if name == "capacitance" else
                    None if circuit is None else getattr(circuit, name)) is None:
                raise ValueError(f"builds: {name} needs a design that has it")
    for name, spread in spreads.items():
        if name not in SPREAD_PARAMETERS:
            raise ValueError(f"spreads: {name} cannot spread; give one of "
                             f"{', '.join(SPREAD_PARAMETERS)}")
        if name in ("resistance", "inductance", "negative_capacitance", "capacitance"):
            value = (capacitance if name == "capacitance" else
                     None if circuit is None else getattr(circuit, name))
            if value is None:
                raise ValueError(f"spreads: {name} needs a design that has it (give the "
                                 f"capacitance, and the circuit that uses {name})")
        else:
            value = p[name]
        samples[name] = _draw(input_stream(seed, name), name, float(value), spread, n,
                              Design.param[name].bounds)
    one = np.ones((n, 1))

    def column(name, nominal_value):
        return (samples[name][:, None] if name in samples else nominal_value * one)

    # κ is the stack's own (a part's property); the ring sees it through compliant links, so
    # each sample's κ_eff and k_sc,eff follow from it and the links as built.
    kappa_stack = column("kappa", p["kappa"])
    if t0.stack_kappa is not None:
        kappa, k_sc = cage.link_compliance(kappa_stack, float(t0.stack_k_sc),
                                           p["link_stiffness"])
        k_sc = k_sc * one
    else:
        kappa, k_sc = kappa_stack, float(t0.k_sc) * one
    k_b = column("k_b", p["k_b"])
    eta_b = column("eta_b", p["eta_b"])
    m_s = (p["k_b"] / (TWO_PI * column("f_nb", p["f_nb"])) ** 2 if "f_nb" in samples
           else float(t0.m_s) * one)
    k_cage = float(t0.k_cage) * one
    if "alpha" in samples:
        k_cage = samples["alpha"][:, None] * float(t0.k_vr_n)
    c = column("capacitance", capacitance) if capacitance is not None else None
    r = ell = cn = None
    if circuit is not None:  # the circuit's parts as built (or as they scatter)
        r = column("resistance", circuit.resistance)
        ell = column("inductance", circuit.inductance) if circuit.inductance else None
        cn = (column("negative_capacitance", circuit.negative_capacitance)
              if circuit.negative_capacitance else None)
    rc = None
    if retune:  # each unit's circuit from its rule, on that unit's stack, cage and C
        tuning = p.get("shunt_tuning", "rule")
        if tuning != "rule":
            raise ValueError(f"retune: re-tuning each unit uses the circuit's rule; this "
                             f"design's circuit is tuned {tuning!r} (choose rule tuning)")
        spread = [k for k in ("resistance", "inductance", "negative_capacitance")
                  if k in samples]
        if spread:
            raise ValueError(f"retune: each unit's circuit is re-tuned, so its {spread[0]} "
                             "cannot spread as well (leave that spread out)")
        rc = 1.0 / (TWO_PI * float(t0.f_n) * np.sqrt(1.0 - kappa**2))  # eq 30, κ_eff
        units = dataclasses.replace(t0, kappa=kappa, k_sc=k_sc, k_b_complex=(
            k_b * (1.0 + 1j * eta_b)), m_s=m_s, k_cage=k_cage, rc=rc)
        if circuit is not None:
            rule = rule_values(circuit.shunt, units, c)
            r = np.broadcast_to(rule[0], (n, 1))
            ell = None if rule[1] is None else np.broadcast_to(rule[1], (n, 1))
            cn = None if rule[2] is None else np.broadcast_to(rule[2], (n, 1))
    metrics = {name: np.empty(n) for name in (
        "peak_ft_db", "peak_ft_frequency_hz", "peak_power_mean_w",
        "peak_power_mean_frequency_hz", "peak_ring_loss_factor", "peak_stack_force_n",
        "peak_stack_voltage_v", "ring_loss_factor_at_peak_ft", "k_vr_built_n_per_m",
        "peak_radial_force_n")}
    band_rows = min(n, BAND_BUILDS)
    ft_band = np.empty((band_rows, f.size))
    power_band = np.empty((band_rows, f.size))
    log_f = np.log(f)
    f_n = np.array([float(t0.f_n)])
    rows = chunk_rows(f.size)
    for start in range(0, n, rows):  # bounded memory: one chunk of builds × the grid at once
        part = slice(start, min(start + rows, n))
        # Re-tuned units without C: the report's resistor at each unit's own R·C (eq 30).
        own_rc = ({} if rc is None or circuit is not None else
                  {"rc": np.broadcast_to(rc, (n, 1))[part]})
        built = dataclasses.replace(t0, **own_rc, kappa=kappa[part], k_sc=k_sc[part], k_b_complex=(
            k_b[part] * (1.0 + 1j * eta_b[part])), m_s=m_s[part], k_cage=k_cage[part])
        # The circuit with its parts as built (or as they scatter) for this chunk's builds.
        sampled = None if circuit is None else _sampled_circuit(circuit, r, ell, cn, part)
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            s = driveline_spectra(f, built, p["f_in"], None if c is None else c[part],
                                  baseline=False,
                                  load_impedance=None if sampled is None else sampled.impedance(f))
        ft = np.abs(s["force_transmissibility"])
        power = s["power_mean"]
        if start < band_rows:
            keep = slice(start, min(part.stop, band_rows))
            ft_band[keep] = decibels(ft[:keep.stop - start])
            power_band[keep] = power[:keep.stop - start]
        f_ft, v_ft = _grid_peak(f, ft)
        metrics["peak_ft_frequency_hz"][part] = f_ft
        metrics["peak_ft_db"][part] = decibels(v_ft)
        metrics["peak_radial_force_n"][part] = p["f_in"] * v_ft
        (metrics["peak_power_mean_frequency_hz"][part],
         metrics["peak_power_mean_w"][part]) = _grid_peak(f, power)
        # Unbounded (NaN, left out of the percentiles) where Re k~_vr reaches zero on the grid.
        metrics["peak_ring_loss_factor"][part] = np.where(
            (s["ring_stiffness"].real <= 0.0).any(axis=1), np.nan,
            _grid_peak(f, s["ring_loss_factor"])[1])
        metrics["peak_stack_force_n"][part] = _grid_peak(f, np.abs(s["stack_force"]))[1]
        metrics["peak_stack_voltage_v"][part] = (
            np.abs(s["stack_voltage"]).max(axis=1) if "stack_voltage" in s else np.nan)
        # The ring loss factor where the FT peak is, by interpolation in log f on the grid.
        metrics["ring_loss_factor_at_peak_ft"][part] = _interp_rows(
            np.log(f_ft), log_f, s["ring_loss_factor"])
        # The ring as built at f_n exactly (the "ring stiffer" check), with its parts.
        metrics["k_vr_built_n_per_m"][part] = built_ring_stiffness(
            built, f_n, None if c is None else c[part], sampled).real[:, 0]
        if progress is not None:
            progress(part.stop, n)
    bands = np.percentile(ft_band, PERCENTILES, axis=0)
    power_bands = np.percentile(power_band, PERCENTILES, axis=0)
    # The baseline (no ring) of each sample's bearing and shaft: its peak at its own natural
    # frequency, or the nearest edge of the grid (closed form, as the one-design summary).
    k_b_s, eta_s, m_s_s = k_b.ravel(), eta_b.ravel(), m_s.ravel()
    baseline_db, _ = driveline.baseline_peaks(np.sqrt(k_b_s / m_s_s) / TWO_PI, eta_s, m_s_s,
                                              k_b_s, f[0], f[-1])
    peak_db = metrics["peak_ft_db"]
    metrics["ft_reduction_db"] = baseline_db - peak_db
    metrics["f_n_target_hz"] = np.full(n, float(t0.f_n))
    metrics = {name: metrics[name] for name in METRIC_ORDER}
    inputs = {**p, "kappa": kappa_stack.ravel(), "k_b": k_b.ravel(), "alpha":
              (samples["alpha"] if "alpha" in samples else p["alpha"])}
    if capacitance is not None:
        inputs["capacitance"] = c.ravel()
    if ell is not None:  # the circuit checks judge the parts as built
        metrics["shunt_inductance_h"] = ell.ravel()
    if cn is not None:
        metrics["shunt_negative_capacitance_f"] = cn.ravel()
        k_cage_s = np.broadcast_to(k_cage, (n, 1)).ravel()
        metrics["negative_capacitance_limit"] = negative_capacitance_limit(
            kappa.ravel(), np.broadcast_to(k_sc, (n, 1)).ravel(), k_cage_s, float(t0.g))
    metrics["stack_k_sc_n_per_m"] = np.full(n, float(
        t0.k_sc if t0.stack_k_sc is None else t0.stack_k_sc))  # the stack's own, as built
    statuses = batch_statuses(inputs, metrics)
    stacked = np.stack(list(statuses.values()))
    failed = (stacked == STATUS_CODES["fail"]).any(axis=0)
    warned = (stacked == STATUS_CODES["warn"]).any(axis=0)
    metrics["verdict"] = np.where(failed, 2, np.where(warned, 1, 0)).astype(np.int8)
    shown = {k: v for k, v in metrics.items() if k not in (
        "f_n_target_hz", "k_vr_built_n_per_m", "ring_loss_factor_at_peak_ft",
        "shunt_inductance_h", "shunt_negative_capacitance_f", "negative_capacitance_limit",
        "stack_k_sc_n_per_m")}
    percentiles = {k: tuple(float(x) for x in np.nanpercentile(v, PERCENTILES))
                   for k, v in shown.items() if k != "verdict" and np.isfinite(v).any()}
    target = None
    if target_peak_ft_db is not None:
        target = float(np.mean(~failed & (peak_db <= target_peak_ft_db)))
    return Tolerance(
        frequency_hz=f, ft_db_bands=bands, power_mean_bands=power_bands, metrics=shown,
        percentiles=percentiles, yield_checks=float(np.mean(~failed)),
        yield_sound=float(np.mean(~failed & ~warned)), yield_target=target,
        samples=samples, spreads=dict(spreads), n=n, seed=seed)


def _sampled_circuit(circuit: Circuit, r, ell, cn, part: slice) -> Circuit:
    """``circuit`` with its parts as sampled for the builds ``part`` (columns)."""
    return Circuit(circuit.shunt, circuit.tuning, r[part],
                   None if ell is None else ell[part], None if cn is None else cn[part],
                   circuit.modal_coupling)


def _interp_rows(x: np.ndarray, xp: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``np.interp(x[i], xp, rows[i])`` for every row at once (``xp`` increasing; ``x``
    clipped to its span)."""
    x = np.clip(x, xp[0], xp[-1])
    j = np.clip(np.searchsorted(xp, x) - 1, 0, xp.size - 2)
    w = (x - xp[j]) / (xp[j + 1] - xp[j])
    idx = np.arange(rows.shape[0])
    return rows[idx, j] * (1.0 - w) + rows[idx, j + 1] * w


def _grid_peak(f: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest value of each row and where, refined by a parabola in log f through the best
    sample and its neighbours (the sample itself on an edge)."""
    rows = np.where(np.isfinite(rows), rows, -np.inf)
    k = rows.argmax(axis=1)
    idx = np.arange(rows.shape[0])
    inner = np.clip(k, 1, f.size - 2)
    y0, y1, y2 = rows[idx, inner - 1], rows[idx, inner], rows[idx, inner + 1]
    x = np.log(f)
    h = x[inner] - x[inner - 1]
    curvature = y0 - 2.0 * y1 + y2
    ok = (k == inner) & (curvature < 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(ok, 0.5 * (y0 - y2) / curvature, 0.0)
        value = np.where(ok, y1 - 0.125 * (y0 - y2) ** 2 / curvature, rows[idx, k])
    freq = np.where(ok, np.exp(x[inner] + shift * h), f[k])
    return freq, value

