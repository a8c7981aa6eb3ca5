"""One sine dwell reduced to the ring's complex dynamic stiffness at the drive frequency.

Each channel is fitted by linear least squares (:func:`numpy.linalg.lstsq`) with a mean, a
linear drift and the drive frequency's first harmonics, not read off a bare FFT bin: the fit
uses any number of cycles (whole or not), takes out a static preload and a slow drift of the
rig, and its covariance gives each dwell's measured scatter, which weights the
identification (:mod:`.identify`). Phasors follow ``y(t) = Re(Y e^{jωt})``, so a channel
``c cos ωt + s sin ωt`` has ``Y = c − js`` and ``k = F/X``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..units import decibels, decibels_scalar

#: Harmonics of the drive fitted besides the fundamental (those under the Nyquist frequency).
HARMONICS = 5
#: The fewest drive cycles a dwell must hold.
MIN_CYCLES = 3.0
#: The most samples a dwell keeps for its hysteresis loop.
LOOP_POINTS = 400
#: The fewest samples per drive cycle (the fundamental and a second harmonic resolved).
MIN_SAMPLES_PER_CYCLE = 4.0


@dataclass(frozen=True)
class Dwell:
    """A reduced dwell.

    Attributes
    ----------
    frequency_hz : float
        Drive frequency [Hz].
    stiffness : complex
        ``k = F/X`` at the drive frequency [N/m].
    stiffness_std : float
        Standard error of each of ``Re k`` and ``Im k`` [N/m] (the fit's covariance, or as the
        record states it).
    voltage_per_displacement : complex or None
        Stack voltage per radial displacement ``V/X`` [V/m], where a voltage is recorded.
    distortion : float or None
        Total harmonic distortion of the force or displacement, the larger [-].
    snr_db : float or None
        The fundamental's RMS over the residual's RMS, the worse channel [dB].
    cycles : float or None
        Drive cycles used [-].
    samples : int or None
        Samples used.
    preload_n : float or None
        The static force (the force channel's mean) [N].
    amplitude_m : float or None
        Displacement amplitude ``|X|`` [m].
    lines : tuple[int, int] or None
        The record's first and last line of the dwell.
    """

    frequency_hz: float
    stiffness: complex
    stiffness_std: float
    voltage_per_displacement: complex | None = None
    distortion: float | None = None
    snr_db: float | None = None
    cycles: float | None = None
    samples: int | None = None
    preload_n: float | None = None
    amplitude_m: float | None = None
    lines: tuple[int, int] | None = None
    #: The last two cycles' dynamic samples ``(x, F)`` [m, N] (mean and drift taken out,
    #: at most :data:`LOOP_POINTS`), for the hysteresis loop; not exported.
    loop: tuple | None = field(default=None, repr=False, compare=False)

    @property
    def loss_factor(self) -> float:
        """``η = Im k / Re k`` [-]."""
        return self.stiffness.imag / self.stiffness.real

    @property
    def stiffness_level_db(self) -> float:
        """ISO 10846-2's dynamic stiffness level ``L_k = 20 log10(|k| / 1 N/m)`` [dB]."""
        return decibels_scalar(abs(self.stiffness))

    @property
    def energy_per_cycle_j(self) -> float | None:
        """Energy dissipated per cycle ``W = π Im(k) |X|²`` [J] (the hysteresis loop's area)."""
        if self.amplitude_m is None:
            return None
        return math.pi * self.stiffness.imag * self.amplitude_m ** 2

    def to_dict(self) -> dict:
        out = {"frequency_hz": self.frequency_hz,
               "stiffness_real_n_per_m": self.stiffness.real,
               "stiffness_imag_n_per_m": self.stiffness.imag,
               "stiffness_std_n_per_m": self.stiffness_std,
               "loss_factor": self.loss_factor,
               "stiffness_level_db": self.stiffness_level_db}
        if self.voltage_per_displacement is not None:
            out["voltage_per_displacement_real_v_per_m"] = self.voltage_per_displacement.real
            out["voltage_per_displacement_imag_v_per_m"] = self.voltage_per_displacement.imag
        for name in ("distortion", "snr_db", "cycles", "samples", "preload_n", "amplitude_m"):
            value = getattr(self, name)
            if value is not None:
                out[name] = value
        if self.amplitude_m is not None:
            out["energy_per_cycle_j"] = self.energy_per_cycle_j
        if self.lines is not None:
            out["lines"] = list(self.lines)
        return out


def design_matrix(t: np.ndarray, frequency_hz: float, harmonics: int) -> np.ndarray:
    """Columns ``1, τ, cos hωt, sin hωt`` (h = 1..harmonics), ``τ`` the centred time."""
    tau = t - t.mean()
    span = max(float(np.ptp(t)), 1e-300)
    cols = [np.ones_like(t), tau / span]
    w = 2.0 * math.pi * frequency_hz
    for h in range(1, harmonics + 1):
        cols.append(np.cos(h * w * t))
        cols.append(np.sin(h * w * t))
    return np.column_stack(cols)


def fitted_harmonics(frequency_hz: float, sample_rate_hz: float) -> int:
    """How many harmonics of the drive lie below the Nyquist frequency, at most
    :data:`HARMONICS` + 1 (the fundamental counted)."""
    return int(max(1, min(HARMONICS + 1, math.floor(0.5 * sample_rate_hz / frequency_hz
                                                     - 1e-9))))


def reduce_dwell(time_s, frequency_hz: float, force_n, displacement_m, voltage_v=None,
                 lines: tuple[int, int] | None = None) -> Dwell:
    """Reduce one sine dwell to :class:`Dwell` (module docstring).

    Parameters
    ----------
    time_s : array_like
        Sample times [s], increasing.
    frequency_hz : float
        Drive frequency [Hz].
    force_n, displacement_m : array_like
        The load cell's force [N] and the radial displacement [m] as sampled, preload and
        drift included.
    voltage_v : array_like, optional
        The stack voltage [V].
    lines : tuple of int, optional
        The record's lines, for messages and the quality table.

    Returns
    -------
    Dwell
    """
    t = np.asarray(time_s, dtype=float)
    channels = [np.asarray(force_n, dtype=float), np.asarray(displacement_m, dtype=float)]
    if voltage_v is not None:
        channels.append(np.asarray(voltage_v, dtype=float))
    y = np.column_stack(channels)
    n = t.size
    rate = (n - 1) / float(t[-1] - t[0])
    harmonics = fitted_harmonics(frequency_hz, rate)
    a = design_matrix(t, frequency_hz, harmonics)
    coef, _, rank, _ = np.linalg.lstsq(a, y, rcond=None)
    resid = y - a @ coef
    dof = max(n - a.shape[1], 1)
    sigma2 = (resid ** 2).sum(axis=0) / dof
    inv = np.linalg.pinv(a.T @ a)
    phasor = coef[2::2] - 1j * coef[3::2]  # harmonic h-1 in row h-1, a channel a column
    # The fundamental's variance per component (cos and sin averaged), per channel.
    var1 = 0.5 * (inv[2, 2] + inv[3, 3]) * sigma2
    f1, x1 = phasor[0, 0], phasor[0, 1]
    k = complex(f1 / x1)
    k_std = abs(k) * math.sqrt(var1[0] / abs(f1) ** 2 + var1[1] / abs(x1) ** 2)
    amp1 = np.abs(phasor[0, :2])
    distortion = None
    if harmonics > 1:
        distortion = float(np.max(np.sqrt((np.abs(phasor[1:, :2]) ** 2).sum(axis=0)) / amp1))
    rms_resid = np.sqrt(sigma2[:2])
    with np.errstate(divide="ignore"):
        snr = decibels((amp1 / math.sqrt(2.0)) / rms_resid)
    v_per_x = complex(phasor[0, 2] / x1) if voltage_v is not None else None
    last = max(int(round(2.0 * rate / frequency_hz)), 2)
    step = -(-last // LOOP_POINTS)
    slow = a[-last::step, :2] @ coef[:2, :2]  # the mean and drift of force, displacement
    dyn = y[-last::step, :2] - slow
    loop = (dyn[:, 1].copy(), dyn[:, 0].copy())
    return Dwell(frequency_hz=float(frequency_hz), stiffness=k, stiffness_std=float(k_std),
                 voltage_per_displacement=v_per_x, distortion=distortion,
                 snr_db=float(np.min(snr)), cycles=float((t[-1] - t[0]) * frequency_hz
                                                         + frequency_hz / rate),
                 samples=int(n), preload_n=float(coef[0, 0]), amplitude_m=float(abs(x1)),
                 lines=lines, loop=loop)
