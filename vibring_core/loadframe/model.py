"""The radial dynamic stiffness each load-frame set-up has in the report's model.

The load frame (Sec. 2.3, Fig. 19) drives the ring radially and measures the force and the
displacement; the ratio is the ring's complex radial stiffness ``k~_vr`` of eq 42 with the
stacks' shunt as wired for that test:

- ``cage``: stacks removed, ``k~ = k_cage (1 + jη_cage)``;
- ``blocked``: stacks replaced by rigid blocks, the links' blocking stiffness alone in the
  stack's place (the report's blocking-stiffness case, Table 8):
  ``k~ = k_cage (1 + jη_cage) + G k_bl``;
- ``ring`` with its shunt: ``k~ = k_cage (1 + jη_cage) + G k_sc,eff H(κ_eff, f, C, z_L)``
  (eqs 20 and 42), the stack seen through its links (:func:`~vibring_core.cage.link_compliance`),
  ``z_L = 0`` short, ``∞`` open, else the circuit's impedance (model-notes, "Shunt circuits").

``G`` is eq 44's linear factor of the link angle, as the ring is evaluated everywhere
(:attr:`~vibring_core.ring.Ring.g`), so a ring identified against these is the ring that
reproduces the tests when evaluated. Departure from the report: the cage's loss factor
``η_cage`` is not in eq 42 (a lossless cage); it is identified here because a real cage
dissipates, and reported beside the ring, which stays the report's lossless-cage model.
"""

from __future__ import annotations

import math

import numpy as np

from .. import cage, stack
from ..shunt import shunt_impedance

#: The set-ups of the contract's ``# test:`` line.
TEST_KINDS = ("ring", "cage", "blocked")
#: The shunts of a ``ring`` test's ``# shunt:`` line.
TEST_SHUNTS = ("short", "open", "resistive", "resonant", "negative_capacitance")


def link_factor(link_angle_deg):
    """``G`` of eq 44 (dimensionless) for the link angle [deg]."""
    return cage.g_linear(np.radians(np.asarray(link_angle_deg, dtype=float)))


def shunt_load(shunt: str, frequency_hz, resistance=None, inductance=None,
               negative_capacitance=None):
    """The shunt's impedance ``z_L`` [Ω] on ``frequency_hz``: 0 short, ``inf`` open, else
    :func:`~vibring_core.shunt.shunt_impedance` of the circuit's parts."""
    f = np.asarray(frequency_hz, dtype=float)
    if shunt == "short":
        return np.zeros(f.shape, dtype=complex)
    if shunt == "open":
        return np.full(f.shape, np.inf, dtype=complex)
    return np.asarray(shunt_impedance(shunt, f, resistance, inductance, negative_capacitance),
                      dtype=complex)


def setup_stiffness(test: str, frequency_hz, *, k_cage, k_sc=None, k_bl=None, kappa=None,
                   capacitance=None, eta_cage=0.0, link_angle=45.0, shunt=None,
                   resistance=None, inductance=None, negative_capacitance=None):
    """Complex radial stiffness [N/m] a load-frame test of ``test`` measures (eqs 20, 42).

    Parameters
    ----------
    test : {"ring", "cage", "blocked"}
        The set-up (module docstring).
    frequency_hz : array_like
        Drive frequencies [Hz]; last axis.
    k_cage : array_like
        Cage radial stiffness [N/m] (eq 42).
    k_sc, kappa, capacitance : array_like, optional
        The stack's own short-circuit stiffness [N/m], coupling [-] and free capacitance [F]
        (``ring`` tests; ``capacitance`` only for a circuit).
    k_bl : array_like, optional
        Link blocking stiffness [N/m] (Table 8); ``None`` or ``inf``: rigid links. Needed by
        ``blocked``.
    eta_cage : array_like
        The cage's loss factor [-] (a departure from eq 42, module docstring).
    link_angle : float
        Unloaded link angle φ [deg].
    shunt : str, optional
        A ``ring`` test's shunt, one of :data:`TEST_SHUNTS`, with its parts ``resistance``
        [Ω], ``inductance`` [H], ``negative_capacitance`` [F].
    """
    f = np.asarray(frequency_hz, dtype=float)
    g = link_factor(link_angle)
    k_c = np.asarray(k_cage, dtype=float) * (1.0 + 1j * np.asarray(eta_cage, dtype=float))
    if test == "cage":
        return k_c * np.ones_like(f)
    k_bl = math.inf if k_bl is None else k_bl
    if test == "blocked":
        return k_c + g * np.asarray(k_bl, dtype=float) * np.ones_like(f)
    if test != "ring":
        raise ValueError(f"test must be one of {', '.join(map(repr, TEST_KINDS))}; "
                         f"got {test!r}")
    kappa_eff, k_sc_eff = cage.link_compliance(kappa, k_sc, k_bl)
    z = shunt_load(shunt, f, resistance, inductance, negative_capacitance)
    c = 1.0 if capacitance is None else capacitance  # C drops out of a short or open stack
    h = stack.stiffness_factor(kappa_eff, f, c, z)
    return cage.ring_complex_stiffness(k_c, k_sc_eff * h, g)
