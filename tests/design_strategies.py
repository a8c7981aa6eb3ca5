"""Hypothesis strategies shared by the ring-as-built tests: designs of every circuit and
tuning, with and without compliant links."""

from hypothesis import strategies as st

from vibring_core import Design, compute_spectra

C = 1.6e-6  # Table 1's stack capacitance [F]
CIRCUITS = [("resistive", "rule"), ("resistive", "manual"), ("resonant", "rule"),
            ("resonant", "manual"), ("negative_capacitance", "rule"),
            ("negative_capacitance", "manual")]


@st.composite
def circuit_designs(draw, unstated_capacitance: bool = True, forces=(10.0,)):
    """A design of any circuit and tuning (manual values about the rule's), rigid links or
    49 / 200 N/µm ones; the report's design may leave C unstated."""
    shunt, tuning = draw(st.sampled_from(CIRCUITS))
    report = (shunt, tuning) == ("resistive", "rule")
    values = dict(kappa=draw(st.floats(0.3, 0.9)), alpha=draw(st.floats(0.0, 0.5)),
                  beta=draw(st.floats(0.7, 0.95)), link_angle=draw(st.floats(25.0, 65.0)),
                  shunt=shunt, shunt_tuning=tuning,
                  capacitance=draw(st.sampled_from([None, C])) if report
                  and unstated_capacitance else C,
                  link_stiffness=draw(st.sampled_from([None, 49e6, 2e8])),
                  f_in=draw(st.sampled_from(forces)))
    if tuning == "manual":
        rule = compute_spectra(Design(**{**values, "shunt_tuning": "rule"}))
        r = rule.derived.r_l_ohm if rule.circuit is None else rule.circuit.resistance
        values["resistance"] = r * draw(st.floats(0.7, 1.4))
        if shunt == "resonant":
            values["inductance"] = rule.circuit.inductance * draw(st.floats(0.97, 1.03))
        if shunt == "negative_capacitance":
            values["negative_capacitance"] = rule.circuit.negative_capacitance * draw(
                st.floats(1.0, 1.2))
    return Design(**values)
