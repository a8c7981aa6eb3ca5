"""Table 10 steps 2-5: size the ring and its resistor for a frequency shift (report Sec. 3.4).

:func:`tune_ring` gives the :class:`RingTuning` constants that the spectra (:mod:`~vibring_core.
study`, steps 6-8) and the design's own cross-checks (:mod:`~vibring_core.design`: the
negative capacitance's stability limit on this ring) both need; it uses the physics modules
only, so either may import it. Broadcasts, as the rest of the core.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import cage, driveline, stack
from .units import TWO_PI
from .validation import as_float


@dataclass(frozen=True)
class RingTuning:
    """Constants of Table 10 steps 2-5 (arrays broadcast like the inputs).

    Attributes are in SI units: ``m_s`` [kg], ``f_n`` [Hz], ``k_vr_n`` [N/m], ``rc`` [s],
    ``eta_max`` [-], ``eta_vr_max`` [-], ``g`` [-], ``k_n`` [N/m], ``h_n`` [-] (complex),
    ``k_sc`` [N/m], ``k_cage`` [N/m], ``k_b_complex`` [N/m], ``tan_phi`` [-], ``kappa`` [-],
    ``alpha`` [-].
    """

    m_s: np.ndarray
    f_n: np.ndarray
    k_vr_n: np.ndarray
    rc: np.ndarray
    eta_max: np.ndarray
    eta_vr_max: np.ndarray
    g: np.ndarray
    k_n: np.ndarray
    h_n: np.ndarray
    k_sc: np.ndarray
    k_cage: np.ndarray
    k_b_complex: np.ndarray
    tan_phi: np.ndarray
    kappa: np.ndarray
    alpha: np.ndarray
    #: The stack's own κ and k_sc when compliant links soften it (``kappa``/``k_sc`` above are
    #: then the effective values, :func:`~vibring_core.cage.link_compliance`); else ``None``.
    stack_kappa: np.ndarray | None = None
    stack_k_sc: np.ndarray | None = None


def tune_ring(kappa, alpha, beta, link_angle, f_nb, k_b, eta_b, link_stiffness=None,
              frequency_tuning: str = "report") -> RingTuning:
    """Size the ring and its shunt for a frequency shift (Table 10 steps 2-5).

    Parameters
    ----------
    kappa : array_like
        Stack coupling factor ``κ`` in (0, 1) [-].
    alpha : array_like
        Cage stiffness ratio ``α`` in [0, 1) [-].
    beta : array_like
        Frequency ratio ``β = f_n/f_n,b`` in (0, 1) [-].
    link_angle : array_like
        Unloaded link angle in (0, 90) [deg].
    f_nb : array_like
        Baseline natural frequency [Hz].
    k_b : array_like
        Bearing stiffness [N/m].
    eta_b : array_like
        Bearing loss factor [-].
    link_stiffness : array_like, optional
        Blocking stiffness ``k_bl`` of the links [N/m] (Table 8); ``None`` for rigid links
        (the report's model).
    frequency_tuning : {"report", "complex"}
        Step 3 as the report does it (the undamped formula) or with the complex ring and
        bearing stiffnesses (:func:`~vibring_core.driveline.ring_stiffness_for_shift_complex`),
        which puts heavily damped rings on target (κ = 0.9: +0.5 % instead of +6 %).

    Returns
    -------
    RingTuning
        ``m_s = k_b/(2πf_n,b)²``; ``f_n = βf_n,b``; ``k_vr,n = k_b k_eff,n/(k_b − k_eff,n)``;
        ``RC = 1/(2πf_n sqrt(1−κ²))`` (eq 30); ``η^max`` (eq 31); ``η_vr^max = (1−α)η^max``;
        ``G`` (eq 44); ``k_n = (1−α)k_vr,n/G``; ``k_sc = k_n/Re(H_n)``; ``k_cage = αk_vr,n``.

    Notes
    -----
    With compliant links the stack is sized as for rigid links (the design), then built with
    links of stiffness ``k_bl`` in series: the ring's ``κ`` and ``k_sc`` become ``κ_eff`` and
    ``k_sc,eff`` (:func:`~vibring_core.cage.link_compliance`), and the resistor is tuned for the
    stack as built (``RC`` of eq 30 with ``κ_eff``); the natural frequency then falls short of
    the target, which is the point of the Table 8 comparison.
    """
    kappa, alpha, beta = as_float(kappa), as_float(alpha), as_float(beta)
    phi = np.radians(link_angle)
    m_s = driveline.shaft_mass(k_b, f_nb)
    f_n = beta * f_nb
    rc = 1.0 / (TWO_PI * f_n * np.sqrt(1.0 - kappa**2))
    eta_max = stack.max_loss_factor(kappa)
    if frequency_tuning == "complex":
        k_vr_n = driveline.ring_stiffness_for_shift_complex(
            k_b, beta, eta_b, cage.ring_loss_factor(eta_max, alpha))
    else:
        k_vr_n = driveline.ring_stiffness_for_shift(k_b, beta)
    g = cage.g_linear(phi)
    k_n = (1.0 - alpha) * k_vr_n / g
    h_n = stack.resistive_stiffness_factor(kappa, f_n, rc)
    k_sc = k_n / h_n.real
    own = {}
    if link_stiffness is not None:
        own = {"stack_kappa": kappa, "stack_k_sc": k_sc}
        kappa, k_sc = cage.link_compliance(kappa, k_sc, link_stiffness)
        rc = 1.0 / (TWO_PI * f_n * np.sqrt(1.0 - kappa**2))
        eta_max = stack.max_loss_factor(kappa)
        h_n = stack.resistive_stiffness_factor(kappa, f_n, rc)
    return RingTuning(
        m_s=m_s, f_n=f_n, k_vr_n=k_vr_n, rc=rc, eta_max=eta_max,
        eta_vr_max=cage.ring_loss_factor(eta_max, alpha), g=g, k_n=k_n, h_n=h_n, k_sc=k_sc,
        k_cage=alpha * k_vr_n, k_b_complex=driveline.complex_spring(k_b, eta_b),
        tan_phi=np.tan(phi), kappa=kappa, alpha=alpha, **own)
