"""One-at-a-time sensitivities (vibring_core.local_sensitivity): the tornado chart's and the
report's numbers, re-tuned and as built, and the same built ring whoever asks."""

import dataclasses
import math

import numpy as np
import pytest

from vibring_core import Design, compute_spectra, ring_spectra, sample
from vibring_core.units import SI
from vibring_core.local_sensitivity import (DEFAULT_TOLERANCES, sensitivity,
                                            spectra_sensitivity)


def test_sensitivity_is_each_input_moved_alone_largest_first():
    design = Design()
    result = sensitivity(design, mode="re-tuned")
    magnitudes = np.maximum(np.abs(result.low), np.abs(result.high))
    assert list(magnitudes) == sorted(magnitudes, reverse=True)
    i = result.names.index("beta")
    moved = sample(design, beta=[0.8 * 0.98, 0.8 * 1.02]).metrics["peak_ft_db"]
    assert result.low[i] == pytest.approx(moved[0] - result.nominal, abs=1e-9)
    assert result.high[i] == pytest.approx(moved[1] - result.nominal, abs=1e-9)
    assert result.labels()[i] == "β ±2 %" and result.labels(SI)[i] == "β ±0.02"
    assert "capacitance" not in result.names  # none given
    assert set(result.names) == set(DEFAULT_TOLERANCES) - {"capacitance"}
    wider = sensitivity(design, {"beta": (0.05, "relative")}, mode="re-tuned")
    j = wider.names.index("beta")
    assert abs(wider.high[j]) > abs(result.high[i]) and wider.labels()[j] == "β ±5 %"


def test_sensitivity_as_built_moves_the_parts_with_the_circuit_fixed():
    """The issue's case: re-tuning hid the resonant shunt's weakness to C (C ±5 % → 0 dB).
    As built, each part moves alone on the built ring: checked against the Ring with that
    part changed and the peak FT of tolerance() (the independent grid path) to 0.02 dB."""
    import dataclasses

    from vibring_core import ring_spectra

    design = Design(capacitance=1.6e-6, shunt="resonant")
    built = sensitivity(design)
    retuned = sensitivity(design, mode="re-tuned")
    i, j = built.names.index("capacitance"), retuned.names.index("capacitance")
    assert abs(retuned.low[j]) < 0.01 and abs(retuned.high[j]) < 0.01
    assert max(abs(built.low[i]), abs(built.high[i])) > 0.3
    ring, line = design.build()
    f_n = design.beta * design.f_nb
    nominal = ring_spectra(ring, line, reference_hz=f_n).summary.peak_ft_db
    for sign, moved in ((-1, built.low[i]), (1, built.high[i])):
        other = dataclasses.replace(ring, capacitance=1.6e-6 * (1 + sign * 0.05))
        exact = ring_spectra(other, line, reference_hz=f_n).summary.peak_ft_db - nominal
        assert moved == pytest.approx(exact, abs=1e-9)
    from vibring_core import tolerance

    grid = tolerance(design, {}, builds={"capacitance": [1.52e-6, 1.68e-6, 1.6e-6]})
    peaks = grid.metrics["peak_ft_db"]
    assert built.low[i] == pytest.approx(peaks[0] - peaks[2], abs=0.02)
    assert built.high[i] == pytest.approx(peaks[1] - peaks[2], abs=0.02)
    assert {"resistance", "inductance", "k_sc", "k_cage"} <= set(built.names)
    assert "beta" not in built.names and "negative_capacitance" not in built.names
    with pytest.raises(ValueError, match="mode must be one of 'as built', 're-tuned'"):
        sensitivity(design, mode="retuned")



def test_the_report_s_sensitivities_are_those_of_the_ring_its_result_evaluated():
    """spectra_sensitivity (the report's default) of a design's result is the page's
    "as built" sensitivity of that design, to the last bit: one built ring."""
    design = Design(kappa=0.8, capacitance=1.6e-6, shunt="resonant")
    page = sensitivity(design)
    report = spectra_sensitivity(compute_spectra(design))
    assert report.names == page.names and report.tolerances == page.tolerances
    np.testing.assert_array_equal(report.low, page.low)
    np.testing.assert_array_equal(report.high, page.high)
    assert report.mode == page.mode == "as built"


def test_a_ring_given_by_its_parts_has_its_own_sensitivities():
    """A prototype's ring (here with a stiffer cage than the design builds) is judged as it
    is: its sensitivities are those of its own parts, not the design's."""
    design = Design(kappa=0.8, capacitance=1.6e-6)
    ring, line = design.build()
    stiffer = dataclasses.replace(ring, k_cage=ring.k_cage * 1.5)
    spectra = ring_spectra(stiffer, line, settings={"points": 801})
    given = spectra_sensitivity(spectra)
    assert given.nominal == pytest.approx(spectra.summary.peak_ft_db, abs=1e-12)
    i = given.names.index("k_cage")
    moved = ring_spectra(dataclasses.replace(stiffer, k_cage=stiffer.k_cage * 1.05), line,
                         settings={"points": 801}).summary.peak_ft_db
    assert given.high[i] == pytest.approx(moved - given.nominal, abs=1e-9)
    own = sensitivity(design)
    assert given.nominal != pytest.approx(own.nominal, abs=0.01)


def test_a_move_past_stability_is_nan_and_counted_largest():
    """A negative capacitance 5 % inside the stability limit (c = 0.95): its C_n − 5 % and
    the stack's C + 5 % make the ring unstable: those moves are nan (no peak, never a
    number) and their rows go first, not hidden at the bottom."""
    design = Design(kappa=0.72, capacitance=1.6e-6, shunt="negative_capacitance",
                    shunt_tuning="manual", resistance=50.0, negative_capacitance=0.95 * 1.6e-6,
                    link_stiffness=49e6, stack_preload=300.0)
    result = sensitivity(design)
    c, n = result.names.index("capacitance"), result.names.index("negative_capacitance")
    assert math.isnan(result.high[c]) and np.isfinite(result.low[c])
    assert math.isnan(result.low[n]) and np.isfinite(result.high[n])
    assert {c, n} == {0, 1}
    assert all(np.isfinite(result.low[2:])) and all(np.isfinite(result.high[2:]))
