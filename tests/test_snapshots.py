"""Golden snapshots: the report presets' data, and one screenshot of the explorer.

Regenerate after an intended change with ``VIBRING_UPDATE_GOLDEN=1 python -m pytest
tests/test_snapshots.py`` and review the diff.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from app.ui.state import PRESETS
from vibring_core import Design, compute_spectra

GOLDEN = Path(__file__).parent / "golden"
ARTIFACTS = Path(__file__).parent / "_artifacts"
UPDATE = os.environ.get("VIBRING_UPDATE_GOLDEN", "") not in ("", "0")

#: Data: model results may not move beyond rounding.
DATA_RTOL = 1e-9
DATA_ATOL = 1e-12
#: Screenshot: a pixel differs when a channel moves by more than PIXEL_LEVEL of 255; at most
#: PIXEL_FRACTION of the pixels may differ (antialiasing noise, not a layout change).
PIXEL_LEVEL = 24
PIXEL_FRACTION = 0.005
DECIMATE = 40


def _preset_data(key):
    _, base, variants = PRESETS[key]
    out = {}
    for label, change in variants:
        s = compute_spectra(Design(**{**base, **change}))
        out[label] = {
            "summary": s.summary.to_dict(),
            "derived": s.derived.to_dict(),
            "frequency_hz": s.frequency_hz[::DECIMATE].tolist(),
            "ft_db": s.force_transmissibility_db[::DECIMATE].tolist(),
            "ring_loss_factor": s.ring_loss_factor[::DECIMATE].tolist(),
            "power_mean_w": s.power_mean[::DECIMATE].tolist(),
            "ring_stiffness_re": s.ring_stiffness.real[::DECIMATE].tolist(),
        }
    return out


def _compare(actual, expected, path="$"):
    if isinstance(expected, dict):
        assert set(actual) == set(expected), path
        for k in expected:
            _compare(actual[k], expected[k], f"{path}.{k}")
    elif isinstance(expected, list):
        np.testing.assert_allclose(actual, expected, rtol=DATA_RTOL, atol=DATA_ATOL,
                                   err_msg=path)
    elif expected is None:
        assert actual is None, path
    else:
        assert actual == pytest.approx(expected, rel=DATA_RTOL, abs=DATA_ATOL), path


@pytest.mark.parametrize("key", ["case1", "case2"])
def test_report_preset_data_snapshot(key):
    path = GOLDEN / f"preset-{key}.json"
    actual = _preset_data(key)
    if UPDATE or not path.exists():
        if not UPDATE:
            pytest.fail(f"golden file {path} is missing; run with VIBRING_UPDATE_GOLDEN=1")
        path.write_text(json.dumps(actual, indent=1) + "\n")
    _compare(actual, json.loads(path.read_text()))


@pytest.mark.browser
def test_explorer_screenshot_snapshot(tmp_path):
    from browser_support import require_chromium
    from PIL import Image, ImageChops

    require_chromium()
    # A process of its own: this is the user's `vibring snapshot`, and Playwright's sync API
    # cannot nest inside the session browser of the other browser tests.
    proc = subprocess.run([sys.executable, "-m", "app", "snapshot", "--output",
                           str(tmp_path), "--width", "1280", "--height", "800"],
                          capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr
    png, spectra_json = proc.stdout.split()
    assert Path(png) == tmp_path / "explorer.png"
    assert json.loads(Path(spectra_json).read_text())["summary"]["peak_ft_db"] == pytest.approx(
        compute_spectra(Design()).summary.peak_ft_db, rel=1e-15)
    golden = GOLDEN / "explorer-1280x800.png"
    if UPDATE:
        golden.write_bytes(Path(png).read_bytes())
    actual = Image.open(png).convert("RGB")
    expected = Image.open(golden).convert("RGB")
    assert actual.size == expected.size == (1280, 800)
    diff = np.asarray(ImageChops.difference(actual, expected)).max(axis=2)
    fraction = float(np.mean(diff > PIXEL_LEVEL))
    if fraction > PIXEL_FRACTION:
        ARTIFACTS.mkdir(exist_ok=True)
        actual.save(ARTIFACTS / "explorer-actual.png")
        Image.fromarray(((diff > PIXEL_LEVEL) * 255).astype("uint8")).save(
            ARTIFACTS / "explorer-diff.png")
    assert fraction <= PIXEL_FRACTION, f"{fraction:.2%} of pixels differ (see {ARTIFACTS})"
