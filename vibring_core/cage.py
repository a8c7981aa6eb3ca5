"""Compression cage: kinematics, ``G`` and the ring's complex stiffness (Sec. 3.2, eqs 32-53).

Angles are in radians in this module (the :class:`~vibring_core.Design` holds degrees).
All functions broadcast over numpy arrays. The cage is linear (Table 4 row 5) and inertia is
neglected (row 8). Symbols: ``a = x_unload − w`` is the unloaded link span, ``x`` the radial
compression of the ring wall, ``φ`` the link angle.
"""

from __future__ import annotations

import numpy as np

from .units import TWO_PI
from .validation import as_float


def link_geometry(x_unload, w, y_unload, link_angle):
    """Fixed link and wall lengths (eqs 32-33).

    Parameters
    ----------
    x_unload : array_like
        Unloaded radial distance between the walls [m].
    w : array_like
        Distance between the inner and outer links [m].
    y_unload : array_like
        Unloaded stack height [m].
    link_angle : array_like
        Unloaded link angle ``φ_unload`` [rad].

    Returns
    -------
    link_length : ndarray
        ``L_link = (x_unload − w) / (2 cos φ)`` [m].
    wall_length : ndarray
        ``L_wall = y_unload + (x_unload − w) tan φ`` [m].
    """
    a = np.asarray(x_unload, dtype=float) - w
    return a / (2.0 * np.cos(link_angle)), y_unload + a * np.tan(link_angle)


def cage_kinematics(x, x_unload, w, y_unload, link_angle):
    """Exact loaded geometry for a radial compression ``x`` (eqs 34-37).

    Parameters
    ----------
    x : array_like
        Radial compression [m], positive inwards.
    x_unload, w, y_unload : array_like
        Geometry of eqs 32-33 [m].
    link_angle : array_like
        Unloaded link angle [rad].

    Returns
    -------
    x_load : ndarray
        Loaded wall distance (eq 34) [m].
    phi_load : ndarray
        Loaded link angle (eq 35) [rad].
    y_load : ndarray
        Loaded stack height (eq 36) [m].
    y_prime : ndarray
        Stack compression ``y' = y_unload − y_load`` (eq 37) [m], compression positive.
    """
    link_length, wall_length = link_geometry(x_unload, w, y_unload, link_angle)
    x_load = np.asarray(x_unload, dtype=float) - x
    span = x_load - w
    phi_load = np.arccos(span / (2.0 * link_length))
    y_load = wall_length - np.sqrt(4.0 * link_length**2 - span**2)
    return x_load, phi_load, y_load, y_unload - y_load


def g_exact(link_angle, deflection_ratio):
    """Exact stiffness transfer function ``G(x)`` (eq 43) [-].

    Parameters
    ----------
    link_angle : array_like
        Unloaded link angle ``φ_unload`` [rad], in (0, π/2).
    deflection_ratio : array_like
        ``r = x/a`` with ``a = x_unload − w`` [-], in (0, 1). Eq 43 depends on ``x`` only
        through this ratio.

    Notes
    -----
    Eq 43, ``G = (a−x)/x [1 − a tanφ / sqrt(a²/cos²φ − (a−x)²)]``, loses all its digits to
    cancellation at small ``x``. With ``t = tanφ`` and ``s = sqrt(t² + 2r − r²)`` it is
    rewritten exactly as ``G = (1−r)(2−r) / (s (s + t))``, which is stable and tends to eq 44
    as ``r → 0``.
    """
    r = np.asarray(deflection_ratio, dtype=float)
    t = np.tan(link_angle)
    s = np.sqrt(t**2 + 2.0 * r - r**2)
    return (1.0 - r) * (2.0 - r) / (s * (s + t))


def g_linear(link_angle):
    """Linearised ``G = 1 + cos2φ / sin²φ`` (eq 44), identical to ``cot²φ`` [-].

    Parameters
    ----------
    link_angle : array_like
        Unloaded link angle [rad], in (0, π/2).
    """
    return 1.0 + np.cos(2.0 * link_angle) / np.sin(link_angle) ** 2


def linearization_error(link_angle, deflection_ratio, alpha=0.0):
    """Relative stiffness overestimate of eq 44 against eq 43, ``k_vr,lin/k_vr,exact − 1`` [-].

    Parameters
    ----------
    link_angle : array_like
        Unloaded link angle [rad].
    deflection_ratio : array_like
        ``x/a`` [-].
    alpha : array_like, default 0
        Cage stiffness ratio; 0 (``k_cage = 0``) is the worst case shown in Fig. 25(b).

    Notes
    -----
    With ``k_cage = α k_vr`` and ``k G_lin = (1 − α) k_vr``, the ratio is
    ``1 / (α + (1 − α) G_exact/G_lin)``.
    """
    ratio = g_exact(link_angle, deflection_ratio) / g_linear(link_angle)
    return 1.0 / (alpha + (1.0 - alpha) * ratio) - 1.0


def link_compliance(kappa, k_sc, link_stiffness):
    """The stack seen through compliant links: a blocking stiffness ``k_bl`` in series with the
    stack along its axis (Sec. 3.3.2, Table 8; model-notes, "Link compliance") [-, N/m].

    ``k_sc,eff = k_sc k_bl/(k_sc + k_bl)`` and ``κ_eff² = κ² k_bl/(k_sc + k_bl)``: the series
    spring put on both ``k_sc`` and ``k_oc = k_sc/(1−κ²)``, then eq 18.

    Parameters
    ----------
    kappa : array_like
        The stack's own coupling factor [-].
    k_sc : array_like
        The stack's own short-circuit stiffness [N/m].
    link_stiffness : array_like
        Link blocking stiffness ``k_bl`` [N/m]; ``inf`` for rigid links.

    Returns
    -------
    kappa_eff, k_sc_eff : ndarray
    """
    kappa, k_sc, k_bl = as_float(kappa), as_float(k_sc), as_float(link_stiffness)
    share = np.where(np.isinf(k_bl), 1.0, k_bl / (k_sc + np.where(np.isinf(k_bl), 1.0, k_bl)))
    return kappa * np.sqrt(share), k_sc * share


def ring_complex_stiffness(k_cage, stack_stiffness, g):
    """Complex ring stiffness ``k~_vr = k_cage + k~ G`` (eq 42) [N/m].

    Parameters
    ----------
    k_cage : array_like
        Cage stiffness [N/m].
    stack_stiffness : array_like
        Complex stack stiffness ``k~`` [N/m].
    g : array_like
        ``G`` from eq 43 or 44 [-].
    """
    return k_cage + stack_stiffness * g


def ring_stiffness(stack_stiffness, g, alpha):
    """Lossless ring stiffness ``k_vr = k G / (1 − α)`` (eqs 46-48) [N/m].

    Parameters
    ----------
    stack_stiffness : array_like
        Lossless stack stiffness ``k`` [N/m] (real part of ``k~``, eq 21).
    g : array_like
        ``G`` [-].
    alpha : array_like
        Cage stiffness ratio ``α = k_cage / k_vr`` (eq 47) [-], in [0, 1).
    """
    return stack_stiffness * g / (1.0 - np.asarray(alpha, dtype=float))


def ring_loss_factor(stack_loss_factor, alpha):
    """Ring loss factor ``η_vr = (1 − α) η`` (eqs 49-50) [-].

    Notes
    -----
    Exact only where ``α`` is evaluated (the study fixes it at ``f_n``); elsewhere the ring loss
    factor is ``Im k~_vr / Re k~_vr`` of eq 42.
    """
    return (1.0 - as_float(alpha)) * stack_loss_factor


def ring_loss_factor_peak(k_cage, k_sc, g, kappa, time_constant, f_min, f_max):
    """Largest ring loss factor ``Im k~_vr / Re k~_vr`` over ``[f_min, f_max]`` and where it is
    (eq 42 with the resistively shunted stack of eq 20), in closed form.

    Parameters
    ----------
    k_cage : array_like
        Cage stiffness [N/m].
    k_sc : array_like
        Short-circuit stack stiffness [N/m].
    g : array_like
        ``G`` (eq 43 or 44) [-].
    kappa : array_like
        Coupling factor ``κ`` [-].
    time_constant : array_like
        ``R_L C`` [s].
    f_min, f_max : array_like
        Band [Hz], ``0 < f_min <= f_max``.

    Returns
    -------
    frequency, value : ndarray
        Frequency of the maximum [Hz] and the maximum ring loss factor [-].

    Notes
    -----
    Not in the report, which evaluates the ring loss factor at ``f_n`` only (eq 50). With
    ``u = ωRC``, ``a = 1 − κ²`` and ``H = (1 + ju)/(1 + jau)`` (eq 20), eq 42 gives
    ``η_vr(u) = A u / (B + C u²)`` with ``A = G k_sc κ²``, ``B = k_cage + G k_sc`` and
    ``C = a (a k_cage + G k_sc)``. That rises then falls in ``u``, with its maximum
    ``A / (2 sqrt(BC))`` at ``u* = sqrt(B/C)``; over a band the maximum is at ``u*`` clamped to
    the band. With ``k_cage = 0`` this is eqs 30-31 (``u* = 1/sqrt(1−κ²)``).
    """
    kap2 = as_float(kappa) ** 2
    a = 1.0 - kap2
    gk = as_float(g) * k_sc
    big_a, big_b, big_c = gk * kap2, k_cage + gk, a * (a * as_float(k_cage) + gk)
    scale = TWO_PI * as_float(time_constant)  # u = scale · f
    u = np.minimum(np.maximum(np.sqrt(big_b / big_c), scale * f_min), scale * f_max)
    return u / scale, big_a * u / (big_b + big_c * u * u)


def force_transfer_ratio(k_cage, ring_stiffness_complex):
    """Force transfer ratio ``FTR = 1 − k_cage / k~_vr`` (eq 53) [-] (complex in general)."""
    return 1.0 - k_cage / ring_stiffness_complex


def stack_force(external_force, link_angle, k_cage, ring_stiffness_complex):
    """Approximate compressive stack force, ``F' = F_ext tanφ_unload FTR`` (eq 52) [N].

    Parameters
    ----------
    external_force : array_like
        Radial ring force ``F_ext`` [N].
    link_angle : array_like
        Unloaded link angle [rad].
    k_cage : array_like
        Cage stiffness [N/m].
    ring_stiffness_complex : array_like
        ``k~_vr`` [N/m].
    """
    return external_force * np.tan(link_angle) * force_transfer_ratio(k_cage,
                                                                      ring_stiffness_complex)


def stack_force_exact(external_force, loaded_link_angle, k_cage, ring_stiffness_complex):
    """Exact compressive stack force, eq 51, with the loaded link angle ``φ_load`` [N].

    The ratio of eq 52 to eq 51 is ``tanφ_unload / tanφ_load`` (Fig. 27).
    """
    return external_force * np.tan(loaded_link_angle) * force_transfer_ratio(
        k_cage, ring_stiffness_complex)


def loaded_link_angle(link_angle, deflection_ratio):
    """Loaded link angle from eq 35 in terms of ``x/a``: ``cosφ_load = (1 − x/a) cosφ`` [rad]."""
    return np.arccos((1.0 - np.asarray(deflection_ratio, dtype=float)) * np.cos(link_angle))
