"""The driveline study with any shunt circuit on the report's hardware (model-notes, "Shunt
circuits"): the circuit values from a rule, the optimum or by hand, and the exact peaks.

Table 10 steps 2-5 size the stack and the cage for the resistive design (:func:`~vibring_core.
study.tune_ring`); only the circuit changes here. With ``x(ω) = jωC z_L`` a polynomial in ω for
each circuit (:func:`~vibring_core.shunt.impedance_polynomial`), eq 20 is
``H = (1 + x)/(1 + (1−κ²) x)`` and eqs 42, 3-4, 53, 14-15 make ``FT``, ``|P_L|/2`` and ``|V|``
ratios of polynomials in ω, so their maxima are found exactly, as for the resistor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import shunt as circuits
from .peaks import polynomial_product, rational_peak, squared_magnitude
from .units import TWO_PI


@dataclass(frozen=True)
class Circuit:
    """A shunt circuit and its values (SI): ``resistance`` [Ω], ``inductance`` [H] (resonant),
    ``negative_capacitance`` [F] (the magnitude ``C_n`` of ``−C_n``), how they were chosen
    (``tuning``) and the driveline mode's ``modal_coupling`` K [-]."""

    shunt: str
    tuning: str
    resistance: float
    inductance: float | None = None
    negative_capacitance: float | None = None
    modal_coupling: float | None = None

    def impedance(self, frequency_hz):
        """``z_L`` [Ω] on ``frequency_hz``."""
        return circuits.shunt_impedance(self.shunt, frequency_hz, self.resistance,
                                        self.inductance, self.negative_capacitance)

    def with_values(self, values) -> "Circuit":
        """The same circuit with its free values (:meth:`values`) replaced."""
        r, second = values[0], (values[1] if len(values) > 1 else None)
        return Circuit(self.shunt, self.tuning, float(r),
                       float(second) if self.shunt == "resonant" else None,
                       float(second) if self.shunt == "negative_capacitance" else None,
                       self.modal_coupling)

    def values(self) -> tuple[float, ...]:
        """The circuit's free values: ``(R,)``, ``(R, L)`` or ``(R, C_n)``."""
        if self.shunt == "resonant":
            return (self.resistance, self.inductance)
        if self.shunt == "negative_capacitance":
            return (self.resistance, self.negative_capacitance)
        return (self.resistance,)


def mode_coupling(t) -> tuple:
    """``(ω_sc, ω_oc, K)`` of the driveline mode for a :class:`~vibring_core.study.RingTuning`
    (the bearing's real stiffness) [rad/s, rad/s, -]: numbers for one design, arrays for many."""
    w_sc, w_oc = circuits.modal_frequencies(np.real(t.k_b_complex), t.m_s, t.k_cage,
                                            t.k_sc, t.g, t.kappa)
    return _value(w_sc), _value(w_oc), _value(circuits.modal_coupling(w_sc, w_oc))


def rule_values(shunt: str, t, capacitance) -> tuple:
    """``(R, L, C_n, K)`` of the tuning rules (:mod:`vibring_core.shunt`) [Ω, H, F, -]: the
    resistor of eq 30 at ``f_n`` (the report's ``R_L^max``), the resonant equal-peak rule on the
    driveline mode, or ``C_n = 1.2 C`` with the eq 30 resistor of the raised coupling; ``None``
    for a value the circuit does not have. Broadcasts over designs."""
    w_sc, w_oc, k = mode_coupling(t)
    if shunt == "resistive":
        return _value(t.rc) / capacitance, None, None, k
    if shunt == "resonant":
        r, ell = circuits.resonant_rule(capacitance, w_sc, w_oc)
        return _value(r), _value(ell), None, k
    r, cn = circuits.negative_capacitance_rule(t.kappa, capacitance, t.f_n)
    return _value(r), None, _value(cn), k


def rule_circuit(shunt: str, t, capacitance: float) -> Circuit:
    """The circuit of :func:`rule_values` for one design."""
    r, ell, cn, k = rule_values(shunt, t, capacitance)
    return Circuit(shunt, "rule", float(r), None if ell is None else float(ell),
                   None if cn is None else float(cn), modal_coupling=float(k))


@dataclass(frozen=True)
class Polynomials:
    """``|FT|² = ft_num/|den|²``, ``|P_L|/2 = power_num/|den|²`` and ``|V|² = voltage_num/|den|²``
    in ``u = ω/scale_omega`` (ascending coefficients); ``scale`` turns [Hz] into ``u``."""

    ft_num: list
    power_num: list
    voltage_num: list
    den: list
    scale: float
    #: ``|F'|² = force_num/|den|²``: the stack force (eq 53, ``F' = F_in tanφ FT·FTR``).
    force_num: list = None


def circuit_polynomials(t, capacitance: float, circuit: Circuit, force_in: float
                        ) -> Polynomials:
    """The responses of Table 10 steps 6-8 with ``circuit`` as ratios of polynomials.

    ``FT = k~_b (k_cage D_H + G k_sc N_H)/den`` with ``N_H = 1 + x``, ``D_H = 1 + (1−κ²) x``,
    ``den = k~_b (k_cage D_H + G k_sc N_H) − m_s ω² ((k~_b + k_cage) D_H + G k_sc N_H)``;
    ``V = d_eff F_in tanφ k~_b G k_sc jω z_L / den`` (eqs 14, 53) and, for these series
    circuits, ``|P_L|/2 = |V|² Re(1/z_L)/2 = ½ (d_eff F_in tanφ |k~_b| G k_sc)² R ω²/|den|²``.

    Broadcasts: with ``t``, ``capacitance`` and the circuit's values arrays of shape ``(n,)``
    (many designs, :mod:`vibring_core.batch_circuits`) each coefficient is such an array.
    """
    omega_n = TWO_PI * _value(t.f_n)
    x, jwz = circuits.impedance_polynomial(circuit.shunt, capacitance, circuit.resistance,
                                           circuit.inductance, circuit.negative_capacitance)
    x = [c * omega_n**k for k, c in enumerate(x)]
    jwz = [c * omega_n**k for k, c in enumerate(jwz)]
    a = 1.0 - _value(t.kappa) ** 2
    gk, kc = _value(t.g) * _value(t.k_sc), _value(t.k_cage)
    kb = _value(t.k_b_complex, complex)
    n_h = [1.0 + x[0], *x[1:]]
    d_h = [1.0 + a * x[0], *(a * c for c in x[1:])]
    ring = [kc * dh + gk * nh for dh, nh in zip(d_h, n_h)]
    numerator = [kb * c for c in ring]
    load = [(kb + kc) * dh + gk * nh for dh, nh in zip(d_h, n_h)]
    mass = polynomial_product([0j, 0j, _value(t.m_s) * omega_n**2], load)
    den = [(numerator[k] if k < len(numerator) else 0j) - mass[k] for k in range(len(mass))]
    d_eff2 = _value(t.kappa) ** 2 * capacitance / _value(t.k_sc)
    drive = d_eff2 * (force_in * _value(t.tan_phi)) ** 2 * abs(kb) ** 2 * gk * gk
    drive_force = (force_in * _value(t.tan_phi)) ** 2
    zero = 0.0 * drive
    return Polynomials(
        force_num=[drive_force * c for c in squared_magnitude([kb * gk * c for c in n_h])],
        ft_num=squared_magnitude(numerator),
        power_num=[zero, zero, 0.5 * drive * circuit.resistance * omega_n**2],
        voltage_num=[drive * c for c in squared_magnitude(jwz)],
        den=den, scale=TWO_PI / omega_n)


def _value(x, kind=float):
    """A tuning constant as a Python number (one design) or as it is (an array of designs)."""
    return kind(x) if np.ndim(x) == 0 else np.asarray(x)


def circuit_peaks(polys: Polynomials, band: tuple[float, float], split: bool = False) -> dict:
    """Exact maxima of ``|FT|``, ``|P_L|/2`` and ``|V|`` over ``band``: name → (f [Hz], value);
    ``split`` for a resonant shunt (two split peaks, :func:`~vibring_core.peaks.rational_peak`)."""
    out = {}
    for name, num in (("ft", polys.ft_num), ("power", polys.power_num),
                      ("voltage", polys.voltage_num)):
        f, v = rational_peak(num, polys.den, polys.scale, *band, split=split)
        out[name] = (f, v if name == "power" else math.sqrt(max(v, 0.0)))
    return out


def peak_ft_db(t, capacitance: float, circuit: Circuit, band: tuple[float, float]) -> float:
    """Peak ``|FT|`` [dB] over ``band`` with ``circuit`` (the optimiser's objective)."""
    polys = circuit_polynomials(t, capacitance, circuit, 1.0)
    _, value = rational_peak(polys.ft_num, polys.den, polys.scale, *band,
                             split=circuit.shunt == "resonant")
    return 10.0 * math.log10(value) if value > 0.0 else -math.inf


def ring_loss_factor_peak(frequency_hz: np.ndarray, ring_loss: np.ndarray
                          ) -> tuple[float, float]:
    """Largest ring loss factor on the samples, refined by a parabola in ``log f`` [Hz, -]."""
    k = int(np.argmax(ring_loss))
    if 0 < k < ring_loss.size - 1:
        x0, x1, x2 = np.log(frequency_hz[k - 1:k + 2])
        y0, y1, y2 = ring_loss[k - 1:k + 2]
        curvature = y0 - 2.0 * y1 + y2
        if curvature < 0.0 and abs((x2 - x1) - (x1 - x0)) < 1e-9 * abs(x1 - x0):
            h = x1 - x0
            return (float(np.exp(x1 + 0.5 * (y0 - y2) / curvature * h)),
                    float(y1 - 0.125 * (y0 - y2) ** 2 / curvature))
    return float(frequency_hz[k]), float(ring_loss[k])


def real_stiffness_polynomial(t, capacitance, circuit: Circuit) -> tuple[list, float]:
    """``Re k~_vr`` up to a positive factor as a real polynomial in ``u = ω/ω_n``: eq 42 with eq
    20 is ``k~_vr = (k_cage D_H + G k_sc N_H)/D_H`` (``N_H = 1 + x``, ``D_H = 1 + (1−κ²)x``,
    :func:`circuit_polynomials`), so ``Re k~_vr = Re[(k_cage D_H + G k_sc N_H) D̄_H]/|D_H|²``
    and its sign is that of the numerator. Returns ``(ascending coefficients, scale)`` with
    ``u = scale · f``; broadcasts over designs as :func:`circuit_polynomials` does."""
    omega_n = TWO_PI * _value(t.f_n)
    x, _ = circuits.impedance_polynomial(circuit.shunt, capacitance, circuit.resistance,
                                         circuit.inductance, circuit.negative_capacitance)
    x = [c * omega_n**k for k, c in enumerate(x)]
    a = 1.0 - _value(t.kappa) ** 2
    gk, kc = _value(t.g) * _value(t.k_sc), _value(t.k_cage)
    n_h = [1.0 + x[0], *x[1:]]
    d_h = [1.0 + a * x[0], *(a * c for c in x[1:])]
    ring = [kc * dh + gk * nh for dh, nh in zip(d_h, n_h)]
    product = polynomial_product(ring, [np.conj(c) for c in d_h])
    return [np.real(c) for c in product], TWO_PI / omega_n


def real_stiffness_zero(t, capacitance, circuit: Circuit, band) -> np.ndarray | float:
    """The lowest frequency in ``band`` where the ring's real stiffness ``Re k~_vr`` reaches
    zero [Hz], ``nan`` where it stays positive: there the ring loss factor ``Im/Re k~_vr`` is
    unbounded (a resonant shunt near its tuning, κ 0.9: Re k~_vr down to −0.19 k_b).

    Exact: the real roots of :func:`real_stiffness_polynomial`, as eigenvalues of its
    companion matrices (:func:`numpy.linalg.eigvals`, stacked: many designs in one call); a
    root counts as real within 1e-7 of its size. Broadcasts over designs."""
    coefficients, scale = real_stiffness_polynomial(t, capacitance, circuit)
    shape = np.broadcast(*coefficients).shape
    c = np.stack([np.broadcast_to(np.asarray(k, dtype=float), shape) for k in coefficients],
                 axis=-1).reshape(-1, len(coefficients))
    lo, hi = (np.broadcast_to(np.asarray(b, dtype=float) * scale, shape).reshape(-1)
              for b in band)
    out = np.full(c.shape[0], np.nan)
    for degree in range(c.shape[1] - 1, 0, -1):  # designs grouped by their true degree
        top = np.abs(c[:, degree])
        rows = np.flatnonzero((top > 1e-300) & (np.abs(c[:, degree + 1:]).max(axis=1, initial=0.0)
                                                == 0.0))
        if rows.size == 0:
            continue
        monic = c[rows, :degree] / c[rows, degree:degree + 1]
        companion = np.zeros((rows.size, degree, degree))
        companion[:, 0, :] = -monic[:, ::-1]
        if degree > 1:
            companion[:, np.arange(1, degree), np.arange(degree - 1)] = 1.0
        roots = np.linalg.eigvals(companion)
        real = np.abs(roots.imag) <= 1e-7 * np.abs(roots)
        u = np.where(real & (roots.real >= lo[rows, None]) & (roots.real <= hi[rows, None]),
                     roots.real, np.inf)
        first = u.min(axis=1)
        out[rows] = np.where(np.isfinite(first), first / scale, np.nan)
    return float(out[0]) if shape == () else out.reshape(shape)
