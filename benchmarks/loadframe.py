"""vibring benchmark: the load frame, test records to a calibrated ring (issue's targets).

    python benchmarks/loadframe.py [--seeds 20] [--output benchmarks/loadframe.json]

The issue's campaign: the Table 1 ring with Con10b links (docs/examples/table1-ring.json, a
cage loss factor of 0.02) tested as cage, blocked, short, open and three resistors (40, 140,
500 Ω), 15 dwells each from 20 Hz to 1 kHz at 20 kHz, 1 % noise, 1 % drift and distortion,
a 200 N preload (:mod:`vibring_core.loadframe.synthetic`). Side by side in one run:

- ``vibring identify`` on the seven CSV files in a child process (wall clock, best of three:
  the command an engineer types, reading included);
- the page's path in this process: the dropped files' bytes read (``app.ui.measured.
  read_uploads``) and the fit (``identify``), as the Measured data card runs them;
- over ``--seeds`` campaigns: every part's error against the truth, and how often the truth
  lies within 1 and 3 standard errors (the honesty of the ± the tool prints).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vibring_core.loadframe import identify  # noqa: E402
from vibring_core.loadframe.synthetic import campaign_records, write_campaign  # noqa: E402
from vibring_core.ring import Ring  # noqa: E402

ETA_CAGE = 0.02
PARTS = ("k_cage", "k_sc", "k_bl", "kappa", "capacitance", "eta_cage")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--output", default=None)
    args = ap.parse_args()
    ring = Ring.from_dict(json.loads((ROOT / "docs/examples/table1-ring.json").read_text())
                          ["ring"])
    truth = dict(k_cage=ring.k_cage, k_sc=ring.k_sc, k_bl=ring.link_stiffness,
                 kappa=ring.kappa, capacitance=ring.capacitance, eta_cage=ETA_CAGE)
    out: dict = {"campaign": "7 tests x 15 dwells, 20 kHz, 1 % noise, drift and distortion"}
    with tempfile.TemporaryDirectory() as tmp:
        paths = write_campaign(tmp, ring, seed=1, eta_cage=ETA_CAGE)
        out["campaign_mb"] = sum(Path(p).stat().st_size for p in paths) / 1e6
        out["rows"] = sum(sum(1 for _ in open(p)) for p in paths)
        walls = []
        for _ in range(3):
            start = time.perf_counter()
            run = subprocess.run([sys.executable, "-m", "app", "identify", *paths],
                                 capture_output=True, text=True, cwd=ROOT)
            walls.append(time.perf_counter() - start)
            assert run.returncode == 0, run.stderr
        out["cli_identify_s"] = min(walls)
        from app.ui.measured import read_uploads

        files = {Path(p).name: Path(p).read_text() for p in paths}
        start = time.perf_counter()
        records, problems = read_uploads(files)
        out["page_read_s"] = time.perf_counter() - start
        assert not problems, problems
        start = time.perf_counter()
        identify(records)
        out["page_fit_s"] = time.perf_counter() - start
    worst, z = {n: 0.0 for n in PARTS}, []
    fit_s = []
    for seed in range(args.seeds):
        records = campaign_records(ring, seed=500 + seed, eta_cage=ETA_CAGE)
        start = time.perf_counter()
        fit = identify(records)
        fit_s.append(time.perf_counter() - start)
        for n in PARTS:
            p = fit.parameters[n]
            worst[n] = max(worst[n], abs(p["value"] - truth[n]) / truth[n])
            z.append(abs(p["value"] - truth[n]) / p["std"])
    z = np.array(z)
    out.update(seeds=args.seeds, worst_relative_error=worst,
               within_3_std=float(np.mean(z < 3)), within_1_std=float(np.mean(z < 1)),
               fit_s_median=float(np.median(fit_s)))
    text = json.dumps(out, indent=2)
    print(text)
    if args.output:
        Path(args.output).write_text(text + "\n")


if __name__ == "__main__":
    main()
