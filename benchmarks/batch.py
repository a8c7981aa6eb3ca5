"""vibring benchmarks: the batched core (sweep) against a Python loop, and a million designs
through ``vibring sweep``, here and on a two-worker ``dask.distributed`` cluster;
``tolerance`` (n = 1000) and ``optimise`` (three free inputs).

    python benchmarks/batch.py [--output benchmarks/batch.json]

Side by side in one run: the 100×100 κ × α map of the issue by ``sweep`` (best of three,
interleaved with the loop's runs) and by a loop of ``compute_spectra(Design(...))`` and
``design_checks`` over the same designs (the loop timed on every 10th design, scaled; it is
linear in the count); then ``vibring sweep`` over 1000 × 1000 designs to a CSV file in a child
process, with its peak memory.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vibring_core import Design, compute_spectra, design_checks, sweep  # noqa: E402


def _cluster_run(cmd: list, tmp: str) -> dict:
    """The same ``vibring sweep`` on a two-worker ``dask.distributed`` cluster started from
    the command line (``dask scheduler`` and ``dask worker --nworkers 2``)."""
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        return {"cluster_wall_s": None}
    dask = str(Path(sys.executable).parent / "dask")
    file = os.path.join(tmp, "scheduler.json")
    quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    scheduler = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                                  "--no-dashboard", "--scheduler-file", file], **quiet)
    worker = None
    try:
        while not os.path.exists(file):
            time.sleep(0.1)
        time.sleep(0.3)
        address = json.loads(Path(file).read_text())["address"]
        worker = subprocess.Popen([dask, "worker", "--scheduler-file", file, "--nworkers", "2",
                                   "--nthreads", "1", "--no-dashboard"], **quiet)
        from dask.distributed import Client

        with Client(address) as client:
            client.wait_for_workers(2, timeout=60)
        t = time.perf_counter()
        subprocess.run([*cmd[:-1], os.path.join(tmp, "cluster.csv"), "--scheduler", address],
                       check=True, cwd=ROOT)
        return {"cluster_wall_s": time.perf_counter() - t, "cluster_workers": 2}
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                proc.terminate()
                proc.wait(timeout=30)


def batched_vs_loop(design, kappa, alpha, every: int):
    """Best of three: ``sweep`` over κ × α, and the Python loop of ``compute_spectra`` +
    ``design_checks`` over every ``every``-th of the same designs, scaled to all of them
    [s, s]; and the sweep."""
    sweep(design, kappa=kappa[:4], alpha=alpha[:4])  # warm up
    pairs = [(k, a) for k in kappa for a in alpha][::every]
    batch_s, loop_s = [], []
    for _ in range(3):
        t = time.perf_counter()
        sw = sweep(design, kappa=kappa, alpha=alpha)
        batch_s.append(time.perf_counter() - t)
        t = time.perf_counter()
        for k, a in pairs:
            d = design.copy(kappa=float(k), alpha=float(a))
            design_checks(d, compute_spectra(d))
        loop_s.append((time.perf_counter() - t) * every)
    return min(batch_s), min(loop_s), sw


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", default=str(ROOT / "benchmarks" / "batch.json"))
    parser.add_argument("--million", type=int, default=1000, help="side of the big sweep")
    args = parser.parse_args(argv)
    base = Design(eta_b=0.01)
    kappa, alpha = np.linspace(0.3, 0.95, 100), np.linspace(0.0, 0.6, 100)
    batch, loop, _ = batched_vs_loop(base, kappa, alpha, every=10)
    n = kappa.size * alpha.size
    results = {
        "designs": n,
        "sweep_s": batch, "sweep_us_per_design": batch / n * 1e6,
        "loop_s": loop, "loop_us_per_design": loop / n * 1e6,
        "speedup": loop / batch,
    }
    # The other circuits by rule, batched (vibring_core.batch_circuits) against the loop: a
    # 64×64 map each, the loop over every 16th design, best of three.
    ck, ca = np.linspace(0.3, 0.95, 64), np.linspace(0.0, 0.6, 64)
    for shunt in ("resonant", "negative_capacitance"):
        circuit = Design(eta_b=0.01, capacitance=1.6e-6, shunt=shunt)
        b, lp, sw = batched_vs_loop(circuit, ck, ca, every=16)
        assert sw.evaluated_in_batch == ck.size * ca.size
        m = ck.size * ca.size
        results.update({f"{shunt}_map_s": b, f"{shunt}_us_per_design": b / m * 1e6,
                        f"{shunt}_loop_us_per_design": lp / m * 1e6,
                        f"{shunt}_speedup": lp / b})
    # Tolerance (n = 1000 on 2001 points) and the optimiser (three free inputs), best of three.
    from vibring_core.optimisation import optimise
    from vibring_core.tolerancing import tolerance

    spreads = {"capacitance": ("normal", 0.05), "kappa": ("uniform", 0.02),
               "k_b": ("normal", 0.1)}
    with_c = Design(capacitance=1.6e-6, eta_b=0.01)
    tolerance(with_c, spreads, n=50)
    tol, opt = [], []
    for _ in range(3):
        t = time.perf_counter()
        tolerance(with_c, spreads, n=1000, seed=0)
        tol.append(time.perf_counter() - t)
        t = time.perf_counter()
        result = optimise(base, free=("kappa", "alpha", "beta"))
        opt.append(time.perf_counter() - t)
    results.update({"tolerance_n1000_s": min(tol), "optimise_3_free_s": min(opt),
                    "optimise_evaluations": result.evaluations,
                    "optimise_peak_ft_db": result.value})
    side = args.million
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "map.csv")
        cmd = [sys.executable, "-m", "app", "sweep", "--kappa", f"0.3:0.95:{side}", "--alpha",
               f"0:0.6:{side}", "--eta-b", "0.01", "--output", out]
        t = time.perf_counter()
        subprocess.run(cmd, check=True, cwd=ROOT)
        wall = time.perf_counter() - t
        size = os.path.getsize(out)
        peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        cluster = _cluster_run(cmd, tmp)
    results.update({
        "cli_designs": side * side, "cli_wall_s": wall, "cli_peak_rss_mb": peak,
        "cli_csv_mb": size / 1e6, **cluster,
    })
    for key, value in results.items():
        print(f"{key:<24} {value:,.3f}" if isinstance(value, float) else f"{key:<24} {value}")
    Path(args.output).write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
