"""Input validation shared by the model functions and :class:`~vibring_core.Design`.

Every failure is a :class:`ValueError` whose message names the parameter, its valid range and
the value received, e.g. ``kappa must be in (0, 1); got 1.5``.
"""

from __future__ import annotations

import math
from numbers import Real

import numpy as np


def format_range(low: float | None, high: float | None, inclusive: tuple[bool, bool]) -> str:
    """Interval notation, e.g. ``(0, 1)`` or ``[0, 1)`` or ``(0, inf)``."""
    left = "[" if inclusive[0] and low is not None else "("
    right = "]" if inclusive[1] and high is not None else ")"
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    return f"{left}{lo}, {hi}{right}"


def _in_range(value: float, low, high, inclusive) -> bool:
    if low is not None and not (value >= low if inclusive[0] else value > low):
        return False
    if high is not None and not (value <= high if inclusive[1] else value < high):
        return False
    return True


def check_scalar(name: str, value, low=None, high=None, inclusive=(False, False)) -> float:
    """Return ``value`` as a float after checking it is a finite number inside the range.

    Raises
    ------
    ValueError
        Naming ``name``, the valid range and the received value.
    """
    rng = format_range(low, high, inclusive)
    if isinstance(value, bool) or not isinstance(value, (Real, np.floating, np.integer)):
        raise ValueError(f"{name} must be a number in {rng}; got {value!r}")
    try:
        value = float(value)
    except OverflowError:  # an integer beyond any float: outside every range
        raise ValueError(f"{name} must be in {rng}; got an integer of "
                         f"{len(str(abs(int(value))))} digits") from None
    if not math.isfinite(value) or not _in_range(value, low, high, inclusive):
        raise ValueError(f"{name} must be in {rng}; got {value:g}")
    return value


def check_array(name: str, value, low=None, high=None, inclusive=(False, False)) -> np.ndarray:
    """Array version of :func:`check_scalar`: every element must be finite and in range."""
    rng = format_range(low, high, inclusive)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numbers in {rng}; got {value!r}") from None
    ok = np.isfinite(arr)
    if low is not None:
        ok &= arr >= low if inclusive[0] else arr > low
    if high is not None:
        ok &= arr <= high if inclusive[1] else arr < high
    if not np.all(ok):
        bad = arr[~ok].ravel()[0]
        raise ValueError(f"{name} must be in {rng}; got {bad:g}")
    return arr


def as_float(x):
    """``x`` for arithmetic: scalars and arrays pass through (fast), anything else becomes a
    float array (lists, tuples). Keeps Python-scalar arithmetic cheap on the hot path."""
    if isinstance(x, (float, int, np.ndarray, np.generic)):
        return x
    return np.asarray(x, dtype=float)
