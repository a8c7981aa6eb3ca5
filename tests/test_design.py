"""Design inputs: defaults, bounds and every validation branch."""

import math
import re

import numpy as np
import pytest

from vibring_core import Design, compute_spectra

# name, a value just outside each bound, the range text the message must quote
OUT_OF_RANGE = [
    ("kappa", 0.0, r"\[0\.001, 0\.999\]"), ("kappa", 1.0, r"\[0\.001, 0\.999\]"),
    ("kappa", 1e-300, r"\[0\.001, 0\.999\]"),
    ("alpha", -0.01, r"\[0, 0\.99\]"), ("alpha", 1.0, r"\[0, 0\.99\]"),
    ("beta", 0.0, r"\[0\.01, 0\.999\]"), ("beta", 1.0, r"\[0\.01, 0\.999\]"),
    ("beta", 1e-300, r"\[0\.01, 0\.999\]"),
    ("link_angle", 0.0, r"\[0\.1, 89\.9\]"), ("link_angle", 90.0, r"\[0\.1, 89\.9\]"),
    ("link_angle", 89.99999999999999, r"\[0\.1, 89\.9\]"),
    ("f_nb", 0.0, r"\[0\.1, 1e\+06\]"), ("f_nb", 2e6, r"\[0\.1, 1e\+06\]"),
    ("f_nb", 1e-300, r"\[0\.1, 1e\+06\]"),
    ("k_b", 0.0, r"\[1, 1e\+13\]"), ("k_b", -5.0, r"\[1, 1e\+13\]"),
    ("eta_b", -0.1, r"\[0, 1\]"), ("eta_b", 1.5, r"\[0, 1\]"),
    ("f_in", 0.0, r"\[1e-06, 1e\+06\]"),
    ("capacitance", 0.0, r"\[1e-12, 1\]"), ("capacitance", 5e-324, r"\[1e-12, 1\]"),
    ("rated_voltage", 0.0, r"\[0\.001, 100000\]"),
    ("deflection_ratio", 0.0, r"\[1e-06, 0\.1\]"), ("deflection_ratio", 0.2, r"\[1e-06, 0\.1\]"),
    ("f_min", 0.0, r"\[0\.001, 1e\+07\]"), ("f_max", 1e8, r"\[0\.001, 1e\+07\]"),
    ("points", 1, r"\[2, 100000\]"), ("points", 100_001, r"\[2, 100000\]"),
]


def test_defaults_are_the_report_study():
    d = Design()
    assert (d.kappa, d.alpha, d.beta, d.link_angle) == (0.7, 0.2, 0.8, 45.0)
    assert (d.f_nb, d.k_b, d.eta_b, d.f_in) == (1000.0, 1e8, 0.01, 10.0)
    assert d.capacitance is None and d.rated_voltage == 200.0 and d.deflection_ratio == 0.002
    assert (d.f_min, d.f_max, d.points) == (10.0, 10_000.0, 2001)


@pytest.mark.parametrize("name,value,rng", OUT_OF_RANGE)
def test_out_of_range_names_parameter_range_and_value(name, value, rng):
    with pytest.raises(ValueError, match=rf"^{name} must be in {rng}; got {re.escape(format(value, 'g'))}$"):
        Design(**{name: value})


@pytest.mark.parametrize("name,value,rng", OUT_OF_RANGE[::2])
def test_out_of_range_assignment_keeps_the_old_value(name, value, rng):
    d = Design()
    before = getattr(d, name)
    with pytest.raises(ValueError, match=rf"^{name} must be in"):
        setattr(d, name, value)
    assert getattr(d, name) == before


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_is_rejected(bad):
    with pytest.raises(ValueError, match=r"^kappa must be in \[0\.001, 0\.999\]; got (nan|inf|-inf)$"):
        Design(kappa=bad)
    with pytest.raises(ValueError, match=r"^k_b must be in"):
        Design(k_b=bad)


@pytest.mark.parametrize("bad", ["0.5", None, True, [0.5]])
def test_not_a_number_is_rejected(bad):
    with pytest.raises(ValueError, match=r"^beta must be a number in \[0\.01, 0\.999\]; got "):
        Design(beta=bad)


def test_points_must_be_an_integer():
    with pytest.raises(ValueError, match=r"^points must be an integer in \[2, 100000\]; got 2.5$"):
        Design(points=2.5)
    assert Design(points=np.int64(11)).points == 11


def test_f_min_must_be_below_f_max():
    with pytest.raises(ValueError, match=r"^f_min must be less than f_max=100 Hz, in \[0\.001, 100\); "
                                         r"got 100$"):
        compute_spectra(Design(f_min=100.0, f_max=100.0))


def test_capacitance_may_be_cleared():
    d = Design(capacitance=1e-6)
    d.capacitance = None
    assert d.capacitance is None


def test_copy_and_repr_round_trip():
    d = Design(kappa=0.9, capacitance=1e-6)
    assert d.copy(alpha=0.1).inputs() == {**d.inputs(), "alpha": 0.1}
    assert eval(repr(d), {"Design": Design}).inputs() == d.inputs()


@pytest.mark.parametrize("name", ["points", "kappa", "k_b"])
def test_an_integer_beyond_any_float_is_a_range_error_not_an_overflow(name):
    """A 400-digit integer (a link's points=999…9 parses to one) once raised OverflowError."""
    with pytest.raises(ValueError, match=rf"^{name} must be in .*; got an integer of 401 digits$"):
        Design(**{name: 10**400})
