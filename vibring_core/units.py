"""Constants and unit conversions shared by the model (one definition each).

The core computes in SI units; the only derived unit it reports is the decibel of a magnitude
ratio (force transmissibility), through :func:`decibels`.
"""

from __future__ import annotations

import math

import numpy as np

#: ``2π``: angular frequency ``ω = 2πf`` [rad/s] from frequency ``f`` [Hz].
TWO_PI = 2.0 * np.pi


def decibels(magnitude):
    """``20 log10(magnitude)`` [dB] of a magnitude ratio (array or scalar)."""
    return 20.0 * np.log10(magnitude)


def decibels_scalar(magnitude: float) -> float:
    """:func:`decibels` of one positive finite float, with :mod:`math` (no numpy overhead)."""
    return 20.0 * math.log10(magnitude)
