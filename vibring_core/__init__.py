"""vibring_core: the vibration-ring model of the NASA Seedling Phase 1 report, in numpy.

Modules follow the physics: :mod:`~vibring_core.stack` (eqs 5-31, Table 3),
:mod:`~vibring_core.cage` (eqs 32-53), :mod:`~vibring_core.driveline` (eqs 1-4),
:mod:`~vibring_core.study` (Table 10) and :mod:`~vibring_core.checks` (design verdicts).
"""

from .checks import Check, design_checks
from .design import Design
from .ring import Driveline, Ring
from .study import Spectra, compute_spectra, ring_spectra
from .design_space import Sweep, sample, sweep
from .optimisation import OptimiseResult, optimise
from .tolerancing import Tolerance, tolerance

__all__ = ["Check", "Design", "Driveline", "OptimiseResult", "Ring", "Spectra", "Sweep",
           "Tolerance", "compute_spectra", "design_checks", "optimise", "ring_spectra",
           "sample", "sweep", "tolerance"]
__version__ = "0.1.0"
