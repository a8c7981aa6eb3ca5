"""The exact peak of a resonant shunt is the larger of its two split peaks (the ring-as-built
issue): at κ 0.0439 the summary said 32.979 dB at 807.7 Hz while the spectrum peaks at
33.103 dB at 792.4 Hz (the two peaks 2 % apart fell in neighbouring coarse cells with no
sample in the valley); the batched path said the same."""

import numpy as np
import pytest

from vibring_core import Design, compute_spectra, sample

DENSE = np.geomspace(10.0, 10_000.0, 400_001)  # 0.0017 % apart: resolves any split here


def _dense_peak_db(design):
    ft = np.abs(compute_spectra(design, DENSE).force_transmissibility)
    return 20 * np.log10(ft.max()), DENSE[ft.argmax()]


@pytest.mark.parametrize("kappa", [0.0347, 0.0439, *np.linspace(0.02, 0.12, 11).round(4)])
def test_the_larger_split_peak_is_found_on_both_paths(kappa):
    design = Design(kappa=float(kappa), capacitance=1.6e-6, shunt="resonant")
    dense_db, dense_f = _dense_peak_db(design)
    s = compute_spectra(design).summary
    assert s.peak_ft_db == pytest.approx(dense_db, abs=1e-5)
    assert s.peak_ft_frequency_hz == pytest.approx(dense_f, rel=2e-5)
    batched = sample(design, kappa=[float(kappa)]).metrics["peak_ft_db"][0]
    assert batched == pytest.approx(dense_db, abs=1e-5)


def test_the_issue_example_numbers():
    s = compute_spectra(Design(kappa=0.0439, capacitance=1.6e-6, shunt="resonant")).summary
    assert s.peak_ft_db == pytest.approx(33.103, abs=5e-4)
    assert s.peak_ft_frequency_hz == pytest.approx(792.4, abs=0.05)
