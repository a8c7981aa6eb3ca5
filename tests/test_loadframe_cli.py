"""``vibring identify`` and ``vibring test-report`` as an engineer runs them: records on disk
in, a fit JSON that is a ring file, a printable page; bad input one line and exit 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vibring_core.loadframe.synthetic import write_campaign
from vibring_core.ring import Ring

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "docs" / "examples" / "loadframe"
HOSTILE = "<img src=x onerror=window.__pwned=1>.csv"


def _cli(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "app", *args], capture_output=True,
                          text=True, timeout=300, cwd=cwd)


@pytest.fixture(scope="module")
def table8_campaign(tmp_path_factory):
    """A campaign of the Table 1 ring with Table 8's Con10b links, on disk, one record under a
    hostile file name."""
    ring = Ring.from_dict(json.loads((ROOT / "docs/examples/table1-ring.json").read_text())
                          ["ring"])
    folder = tmp_path_factory.mktemp("campaign")
    paths = write_campaign(folder, ring, frequencies_hz=np.geomspace(20, 1000, 8), seed=9)
    hostile = folder / HOSTILE
    Path(paths[-1]).rename(hostile)
    return ring, [*paths[:-1], str(hostile)]


@pytest.mark.slow
def test_identify_writes_the_fit_as_the_issue_names_it(table8_campaign, tmp_path):
    ring, paths = table8_campaign
    out = tmp_path / "fit.json"
    run = _cli("identify", *paths, "--output", str(out))
    assert run.returncode == 0, run.stderr
    fit = json.loads(out.read_text())
    assert set(fit) >= {"parameters", "correlation", "identifiable", "combinations",
                        "residuals", "ring"}
    assert set(fit["parameters"]) >= {"k_cage", "k_sc", "k_bl", "kappa", "capacitance"}
    for name, truth in (("k_sc", ring.k_sc), ("k_bl", ring.link_stiffness),
                        ("capacitance", ring.capacitance)):
        p = fit["parameters"][name]
        assert p["value"] == pytest.approx(truth, rel=0.02) and p["std"] > 0, name
        assert fit["identifiable"][name]
    assert fit["parameters"]["k_sc"]["unit"] == "N/m"
    assert len(fit["residuals"]) == len(paths)
    assert all(len(r["dwells"]) == 8 for r in fit["residuals"])
    # The fit is a ring file: the calibrated ring evaluated in the driveline.
    spectra = _cli("spectra", "--ring", str(out))
    assert spectra.returncode == 0, spectra.stderr
    assert json.loads(spectra.stdout)["ring"]["k_sc"] == fit["parameters"]["k_sc"]["value"]
    check = _cli("check", "--ring", str(out), "--format", "text")
    assert check.returncode in (0, 1) and "verdict:" in check.stdout


@pytest.mark.slow
def test_fixing_parts_from_a_start_ring(table8_campaign, tmp_path):
    _, paths = table8_campaign
    run = _cli("identify", *paths, "--free", "k_sc,kappa", "--ring",
               str(ROOT / "docs/examples/table1-ring.json"))
    assert run.returncode == 0, run.stderr
    fit = json.loads(run.stdout)
    assert [n for n, p in fit["parameters"].items() if p["free"]] == ["k_sc", "kappa"]
    assert fit["ring"]["resistance"] == 140.0  # the start ring's circuit, as built


@pytest.mark.slow
def test_the_test_report_shows_the_campaign_and_escapes_its_names(table8_campaign, tmp_path):
    _, paths = table8_campaign
    out = tmp_path / "test.html"
    run = _cli("test-report", *paths, "--kappa", "0.72", "--capacitance", "1.6e-6",
               "--loop", "ring-r140.csv:100", "--output", str(out))
    assert run.returncode == 0, run.stderr
    page = out.read_text()
    assert "<img src=x" not in page and "&lt;img src=x onerror" in page
    for text in ("Parts identified", "Dwell quality", "hysteresis loop: ring-r140.csv, 106.9 Hz",
                 "design intent", "calibrated prototype", "N/µm", "± "):
        assert text in page, text
    assert page.count("<svg") == 2 + 2 * len(paths)


@pytest.mark.parametrize("args, match", [
    (["identify", "nothere.csv"], r"^vibring: error: nothere\.csv: cannot read it"),
    (["identify", "{campaign}/cage.csv", "--free", "k_foo"],
     r"^vibring: error: free part 'k_foo' is not one of"),
    (["test-report", "{campaign}/cage.csv", "--loop", "cage.csv"],
     r"^vibring: error: --loop must be FILE:HZ"),
    (["test-report", "{campaign}/cage.csv", "--loop", "other.csv:100"],
     r"^vibring: error: --loop other\.csv:100: no record named 'other\.csv'"),
    (["identify", "{campaign}/cage.csv", "--ring", "nothere.json"],
     r"^vibring: error: --ring nothere\.json: cannot read it"),
])
@pytest.mark.slow
def test_bad_input_is_one_line_and_exit_2(table8_campaign, args, match):
    folder = str(Path(table8_campaign[1][0]).parent)
    run = _cli(*[a.replace("{campaign}", folder) for a in args])
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in run.stderr
    import re

    assert re.search(match, lines[0]), lines[0]


@pytest.mark.slow
def test_the_example_campaign_identifies_its_prototype():
    """docs/examples/loadframe: the README's walk-through."""
    paths = sorted(str(p) for p in EXAMPLE.glob("*.csv"))
    assert len(paths) == 7
    run = _cli("identify", *paths)
    assert run.returncode == 0, run.stderr
    fit = json.loads(run.stdout)
    assert all(fit["identifiable"].values())
    assert fit["parameters"]["k_bl"]["value"] == pytest.approx(49e6, rel=0.02)
