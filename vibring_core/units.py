"""Constants and unit conversions shared by the model (one definition each).

The core computes in SI units; the only derived unit it reports is the decibel of a magnitude
ratio (force transmissibility), through :func:`decibels`. What is *shown* (the explorer, the
report) is in a :class:`UnitSystem`: :data:`ENGINEERING` (N/µm, µF, mW, %) or :data:`SI`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: ``2π``: angular frequency ``ω = 2πf`` [rad/s] from frequency ``f`` [Hz].
TWO_PI = 2.0 * np.pi


def decibels(magnitude):
    """``20 log10(magnitude)`` [dB] of a magnitude ratio (array or scalar)."""
    return 20.0 * np.log10(magnitude)


def decibels_scalar(magnitude: float) -> float:
    """:func:`decibels` of one positive finite float, with :mod:`math` (no numpy overhead)."""
    return 20.0 * math.log10(magnitude)


#: The "unit" of a fraction (a spread, a share, a relative error): ``%`` in engineering units,
#: ``-`` (a plain number) in SI; :meth:`UnitSystem.unit` and :meth:`UnitSystem.size` take it.
FRACTION = "fraction"


@dataclass(frozen=True)
class UnitSystem:
    """How a quantity held in SI is shown: the unit it is written in, and how a fraction (a
    spread, a share, a relative error) is written.

    The core computes in SI whatever the system; a system only changes what is shown: the
    explorer's page, its messages and plotted-data file, and the printable report
    (``vibring report --units``). Machine-readable exports (JSON, CSV, netCDF) stay SI and
    say so.

    Attributes
    ----------
    name : str
        ``"engineering"`` or ``"SI"`` (its key in links and on the command line).
    sizes : dict
        SI unit → ``(shown unit, SI value of one shown unit)``, e.g. ``"N/m": ("N/µm", 1e6)``;
        a unit not listed is shown as it is.
    percent : bool
        Fractions in percent (``5 %``) rather than as numbers (``0.05``).
    """

    name: str
    sizes: dict = field(default_factory=dict)
    percent: bool = False

    def unit(self, si_unit: str) -> str:
        """The shown unit of a quantity held in ``si_unit`` (``"N/m"`` → ``"N/µm"``;
        :data:`FRACTION` → ``"%"`` or ``"-"``)."""
        if si_unit == FRACTION:
            return self.fraction_unit
        return self.sizes.get(si_unit, (si_unit, 1.0))[0]

    def size(self, si_unit: str) -> float:
        """SI value of one shown unit of a quantity held in ``si_unit`` (``"N/m"`` → 1e6;
        :data:`FRACTION` → 0.01 or 1)."""
        if si_unit == FRACTION:
            return self.fraction_size
        return self.sizes.get(si_unit, (si_unit, 1.0))[1]

    def shown(self, value, si_unit: str):
        """``value`` [``si_unit``] in the shown unit (array or scalar; ``None`` stays)."""
        return None if value is None else value / self.size(si_unit)

    def text(self, value, si_unit: str, digits: str = ".4g") -> str:
        """``"49 N/µm"``: a value [``si_unit``] formatted (``digits``) with its shown unit
        (none for a ratio ``-``); ``"none"`` for ``None``."""
        if value is None:
            return "none"
        unit = self.unit(si_unit)
        number = format(value / self.size(si_unit), digits)
        return number if unit in ("-", "") else f"{number} {unit}"

    @property
    def fraction_unit(self) -> str:
        """The unit fractions are shown in: ``"%"`` or ``"-"``."""
        return "%" if self.percent else "-"

    @property
    def fraction_size(self) -> float:
        """A shown fraction's size: 0.01 (percent) or 1."""
        return 0.01 if self.percent else 1.0

    def fraction(self, value: float, digits: str = ".3g", signed: bool = False) -> str:
        """A fraction: ``"5 %"`` / ``"+1.2 %"`` (percent) or ``"0.05"`` / ``"+0.012"``.
        ``digits`` is the percent's format; a fixed-point one (``".1f"``) gets two more
        decimals as a plain fraction (99.8 % is 0.998), a significant-digit one stays."""
        sign = "+" if signed else ""
        if self.percent:
            return f"{format(value * 100.0, sign + digits)} %"
        if digits.endswith("f"):
            digits = f".{int(digits[1:-1] or 6) + 2}f"
        return format(value, sign + digits)


#: Engineering units, the explorer's default: stiffness in N/µm, compliance in µm/N,
#: capacitance in µF, power in mW, inductance in mH, lengths in mm, fields in kV/mm,
#: fractions in percent.
ENGINEERING = UnitSystem("engineering", {
    "N/m": ("N/µm", 1e6), "m/N": ("µm/N", 1e-6), "F": ("µF", 1e-6), "W": ("mW", 1e-3),
    "H": ("mH", 1e-3), "m": ("mm", 1e-3), "m²": ("mm²", 1e-6), "V/m": ("kV/mm", 1e6),
    "s": ("ms", 1e-3)}, percent=True)

#: SI units as the core holds them (N/m, m/N, F, W, H, m, V/m, s), fractions as numbers.
SI = UnitSystem("SI")

#: The unit systems by name, the default first.
UNIT_SYSTEMS = {system.name: system for system in (ENGINEERING, SI)}


def unit_system(name) -> UnitSystem:
    """The :class:`UnitSystem` called ``name`` (``"engineering"`` or ``"SI"``, any case; a
    system is returned as it is).

    Raises
    ------
    ValueError
        ``"units must be one of engineering, SI; got 'cgs'"``.
    """
    if isinstance(name, UnitSystem):
        return name
    for key, system in UNIT_SYSTEMS.items():
        if isinstance(name, str) and name.strip().lower() == key.lower():
            return system
    text = repr(name) if not isinstance(name, str) else repr(name[:40])
    raise ValueError(f"units must be one of {', '.join(UNIT_SYSTEMS)}; got {text}")
