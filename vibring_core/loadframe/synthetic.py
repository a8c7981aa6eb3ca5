"""Synthetic load-frame records of a known ring: for tests, benchmarks and the example.

A record is what the rig of Sec. 2.3 would write for a ring whose parts are known: each dwell a
displacement-controlled sine on a static preload, the force from the model's complex stiffness
(:func:`~.model.setup_stiffness`), with the rig's imperfections added on purpose:

- white noise on each channel, ``noise`` times that channel's amplitude (RMS);
- a linear drift of the force and displacement over each dwell (``drift`` of the amplitude);
- the load cell's harmonic distortion (``distortion``: the 2nd and 3rd harmonics of the force
  at that share of the fundamental, half each);
- a static preload ``preload_n`` (and the static displacement it gives).

Ring tests other than the short circuit also record the stack voltage
(:func:`voltage_per_displacement`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import stack
from ..ring import Ring
from .model import setup_stiffness, shunt_load


@dataclass(frozen=True)
class TestPlan:
    """One test of a synthetic campaign: the set-up and its shunt's parts."""

    __test__ = False  # not a pytest class

    test: str
    shunt: str | None = None
    resistance: float | None = None
    inductance: float | None = None
    negative_capacitance: float | None = None

    @property
    def name(self) -> str:
        if self.test != "ring":
            return self.test
        if self.shunt == "resistive":
            return f"ring-r{self.resistance:g}"
        return f"ring-{self.shunt}"


def campaign_plan(resistances=(40.0, 140.0, 500.0)) -> tuple[TestPlan, ...]:
    """The issue's campaign: cage, blocked, short, open and three resistors [Ω]."""
    return (TestPlan("cage"), TestPlan("blocked"), TestPlan("ring", "short"),
            TestPlan("ring", "open"),
            *(TestPlan("ring", "resistive", resistance=r) for r in resistances))


def ring_parts(ring: Ring, eta_cage: float = 0.0) -> dict:
    """The model parts of ``ring`` (:func:`~.model.setup_stiffness`'s keywords)."""
    return dict(k_cage=ring.k_cage, k_sc=ring.k_sc, k_bl=ring.link_stiffness,
                kappa=ring.kappa, capacitance=ring.capacitance, eta_cage=eta_cage,
                link_angle=ring.link_angle)


def voltage_per_displacement(ring: Ring, plan: TestPlan, frequency_hz) -> np.ndarray:
    """Stack voltage per radial displacement ``V/X`` [V/m] of a ring test: the stack moves
    ``u = X cot φ`` for a radial ``X`` (eq 44, ``G = cot²φ``), carries ``F' = k~ u`` (the stack
    seen through its links) and its voltage is eq 14's for that force and the circuit's
    ``z_L``, as :func:`~vibring_core.study.driveline_spectra` computes it."""
    f = np.asarray(frequency_hz, dtype=float)
    kappa, k_sc = ring.stack_as_seen()
    c = ring.capacitance
    z = shunt_load(plan.shunt, f, plan.resistance, plan.inductance, plan.negative_capacitance)
    k_stack = stack.complex_stiffness(k_sc, kappa, f, c, z)
    d = stack.piezo_constant(kappa, c, k_sc)
    x_stack = 1.0 / math.tan(math.radians(ring.link_angle))
    force = k_stack * x_stack
    if plan.shunt == "open":  # eq 14's limit z_L → ∞
        return np.asarray(-d * force / c, dtype=complex)
    return np.asarray(stack.stack_voltage(force, d, c, f, z), dtype=complex)


def dwell_samples(k: complex, frequency_hz: float, *, rng: np.random.Generator,
                  sample_rate_hz: float = 20e3, cycles: float = 10.0, min_duration_s=0.0,
                  amplitude_m: float = 1e-6, preload_n: float = 200.0, noise: float = 0.01,
                  drift: float = 0.01, distortion: float = 0.01, static_stiffness=None,
                  voltage_per_m: complex | None = None) -> dict:
    """One dwell's samples: ``time_s``, ``force_n``, ``displacement_m`` (and ``voltage_v``)."""
    duration = max(cycles / frequency_hz, min_duration_s)
    n = int(round(duration * sample_rate_hz))
    t = np.arange(n) / sample_rate_hz
    w = 2.0 * math.pi * frequency_hz
    phase = rng.uniform(0.0, 2.0 * math.pi)
    e = np.exp(1j * (w * t + phase))
    x_dyn = amplitude_m * e
    f_dyn = k * x_dyn
    f_amp = abs(k) * amplitude_m
    ramp = t / max(t[-1], 1e-12) - 0.5
    k_static = abs(k) if static_stiffness is None else static_stiffness
    x = (x_dyn.real + preload_n / k_static + drift * amplitude_m * ramp
         + noise * amplitude_m * rng.standard_normal(n))
    h2 = 0.5 * distortion * f_amp * np.cos(2.0 * (w * t + phase) + 0.3)
    h3 = 0.5 * distortion * f_amp * np.cos(3.0 * (w * t + phase) + 1.1)
    force = (f_dyn.real + preload_n + drift * f_amp * ramp + h2 + h3
             + noise * f_amp * rng.standard_normal(n))
    out = {"time_s": t, "force_n": force, "displacement_m": x}
    if voltage_per_m is not None:
        v_dyn = voltage_per_m * x_dyn
        out["voltage_v"] = v_dyn.real + noise * abs(voltage_per_m) * amplitude_m \
            * rng.standard_normal(n)
    return out


def record_table(ring: Ring, plan: TestPlan, frequencies_hz, *, seed: int = 0,
                 eta_cage: float = 0.0, deflection_ratio: float | None = None,
                 **dwell_options) -> tuple[list[str], list[str], np.ndarray]:
    """A record's comment lines, column names and data rows for ``plan`` on ``ring``."""
    rng = np.random.default_rng(seed)
    f = np.asarray(frequencies_hz, dtype=float)
    k = setup_stiffness(plan.test, f, shunt=plan.shunt, resistance=plan.resistance,
                        inductance=plan.inductance,
                        negative_capacitance=plan.negative_capacitance,
                        **ring_parts(ring, eta_cage))
    with_voltage = plan.test == "ring" and plan.shunt not in ("short",)
    v = voltage_per_displacement(ring, plan, f) if with_voltage else None
    head = [f"# test: {plan.test}"]
    if plan.test == "ring":
        head.append(f"# shunt: {plan.shunt}")
        for key, value in (("resistance_ohm", plan.resistance),
                           ("inductance_h", plan.inductance),
                           ("negative_capacitance_f", plan.negative_capacitance)):
            if value is not None:
                head.append(f"# {key}: {value!r}")
    head.append(f"# link_angle_deg: {ring.link_angle!r}")
    if deflection_ratio is not None:
        head.append(f"# deflection_ratio: {deflection_ratio!r}")
    head.append(f"# source: synthetic (vibring_core.loadframe.synthetic), seed {seed}")
    names = ["frequency_hz", "time_s", "force_n", "displacement_m"]
    if v is not None:
        names.append("voltage_v")
    static = abs(k[0])
    blocks = []
    for i, fi in enumerate(f):
        s = dwell_samples(complex(k[i]), float(fi), rng=rng, static_stiffness=static,
                          voltage_per_m=None if v is None else complex(v[i]), **dwell_options)
        blocks.append(np.column_stack([np.full(s["time_s"].size, fi), s["time_s"],
                                       s["force_n"], s["displacement_m"],
                                       *([s["voltage_v"]] if v is not None else [])]))
    return head, names, np.concatenate(blocks)


def record_text(ring: Ring, plan: TestPlan, frequencies_hz, digits: int = 9,
                **options) -> str:
    """A whole record in the CSV contract (:mod:`.records`) for ``plan`` on ``ring``
    (:func:`record_table`'s options), ``digits`` significant digits a value."""
    import io

    head, names, data = record_table(ring, plan, frequencies_hz, **options)
    out = io.StringIO()
    out.write("\n".join(head) + "\n" + ",".join(names) + "\n")
    np.savetxt(out, data, fmt=f"%.{digits}g", delimiter=",")
    return out.getvalue()


def write_campaign(folder, ring: Ring, plans=None, frequencies_hz=None, *, seed: int = 0,
                   eta_cage: float = 0.0, digits: int = 9, **dwell_options) -> list:
    """Write one record per test of ``plans`` (default :func:`campaign_plan`) to ``folder``;
    15 dwells from 20 Hz to 1 kHz by default. Returns the paths."""
    import os

    os.makedirs(folder, exist_ok=True)
    plans = campaign_plan() if plans is None else plans
    f = np.geomspace(20.0, 1000.0, 15) if frequencies_hz is None else frequencies_hz
    paths = []
    for i, plan in enumerate(plans):
        path = os.path.join(folder, f"{plan.name}.csv")
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(record_text(ring, plan, f, digits=digits, seed=seed * 1000 + i,
                                 eta_cage=eta_cage, **dwell_options))
        paths.append(path)
    return paths


def campaign_records(ring: Ring, plans=None, frequencies_hz=None, *, seed: int = 0,
                     eta_cage: float = 0.0, **dwell_options) -> list:
    """The campaign of :func:`write_campaign` in memory: the same tables through the same
    checks and reduction, without the text round trip."""
    from .records import check_campaign, record_from_table

    plans = campaign_plan() if plans is None else plans
    f = np.geomspace(20.0, 1000.0, 15) if frequencies_hz is None else frequencies_hz
    records = []
    for i, plan in enumerate(plans):
        head, names, data = record_table(ring, plan, f, seed=seed * 1000 + i,
                                         eta_cage=eta_cage, **dwell_options)
        records.append(record_from_table(f"{plan.name}.csv", head, names, data))
    check_campaign(records)
    return records



def write_example(folder) -> list:
    """The example campaign of ``docs/examples/loadframe`` (the README's walk-through): the
    Table 1 ring of ``docs/examples/table1-ring.json`` with a cage loss factor of 0.02,
    8 dwells of 5 cycles from 20 Hz to 1 kHz at 10 kHz, 7 digits (small enough to keep in
    the repository). ``python -m vibring_core.loadframe.synthetic FOLDER`` writes it."""
    import json
    import os

    here = os.path.dirname(os.path.abspath(__file__))
    path = os.path.join(here, "..", "..", "docs", "examples", "table1-ring.json")
    with open(path, encoding="utf-8") as fh:
        ring = Ring.from_dict(json.load(fh)["ring"])
    return write_campaign(folder, ring, frequencies_hz=np.geomspace(20.0, 1000.0, 8),
                          seed=2026, eta_cage=0.02, sample_rate_hz=10e3, cycles=5.0,
                          digits=7)


if __name__ == "__main__":  # pragma: no cover
    import sys

    print("\n".join(write_example(sys.argv[1] if len(sys.argv) > 1 else ".")))
