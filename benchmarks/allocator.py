"""The server's C allocator against the model's own work (issue 28 #15: a tolerance run took
~110 ms longer in the server than in a plain process): each candidate allocator runs the same
work in a fresh process, interleaved rounds, side by side in one run.

    python benchmarks/allocator.py [--rounds 3] [--output benchmarks/allocator.json]

Candidates (``vibring serve`` runs itself again on the one it chooses, ``app.cli.serving``):
``pymalloc`` (Python's default), ``glibc`` (``PYTHONMALLOC=malloc``), ``jemalloc`` with the
server's ``MALLOC_CONF`` of before (``background_thread:true,dirty_decay_ms:1000,
muzzy_decay_ms:0``), ``jemalloc+thp`` (the same, and ``thp:always``: its large extents on
transparent huge pages) and ``jemalloc+oversize`` (the same, and ``oversize_threshold:0``:
no dedicated arena for allocations over 8 MiB, whose freed pages it never keeps, so that the
next large array faults them in again; they decay as the others do, after ~1 s). Each process times, p50 over its repetitions:

* ``tolerance_s``: :func:`vibring_core.tolerance` of the Tolerances card's default run (1000
  builds, C ±5 % and κ ±2 %, C = 1.6 µF), on a worker thread as the page runs it;
* ``map_s``: the 64×64 batched design map (:func:`vibring_core.sweep` over κ and α);
* ``spectra_ms``: one :func:`vibring_core.compute_spectra` (a slider step's model);
* ``rss_mb`` after the work, and ``rss_idle_mb`` 3 s later (what it handed back).
"""

from __future__ import annotations

import argparse
import ctypes.util
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, statistics, sys, threading, time
sys.path.insert(0, sys.argv[1])
import numpy as np
from vibring_core import Design, compute_spectra, sweep, tolerance

def rss_mb():
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024

design = Design(capacitance=1.6e-6)
spreads = {"capacitance": ("normal", 0.05), "kappa": ("normal", 0.02)}
out = {}

def timed(f, n):
    f()
    times = []
    for _ in range(n):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return statistics.median(times)

def on_thread():
    out["tolerance_s"] = timed(lambda: tolerance(design, spreads, n=1000, seed=0), 9)

worker = threading.Thread(target=on_thread)
worker.start()
worker.join()
axes = dict(kappa=np.linspace(0.05, 0.99, 64), alpha=np.linspace(0.0, 0.6, 64))
out["map_s"] = timed(lambda: sweep(design, **axes), 9)
out["spectra_ms"] = 1e3 * timed(lambda: compute_spectra(design.copy(kappa=0.71)), 50)
out["rss_mb"] = rss_mb()
time.sleep(3.0)
out["rss_idle_mb"] = rss_mb()
print(json.dumps(out))
"""

OLD_CONF = "background_thread:true,dirty_decay_ms:1000,muzzy_decay_ms:0"


def candidates() -> dict[str, dict]:
    """Name → the environment changes of each allocator this machine has."""
    base = {k: v for k, v in os.environ.items()
            if k not in ("PYTHONMALLOC", "LD_PRELOAD", "MALLOC_CONF")}
    out = {"pymalloc": base, "glibc": {**base, "PYTHONMALLOC": "malloc"}}
    jemalloc = ctypes.util.find_library("jemalloc")
    if jemalloc:
        je = {**base, "PYTHONMALLOC": "malloc", "LD_PRELOAD": jemalloc}
        out["jemalloc"] = {**je, "MALLOC_CONF": OLD_CONF}
        out["jemalloc+thp"] = {**je, "MALLOC_CONF": OLD_CONF + ",thp:always"}
        out["jemalloc+oversize"] = {**je, "MALLOC_CONF": OLD_CONF + ",oversize_threshold:0"}
    return out


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--output", type=Path, default=ROOT / "benchmarks" / "allocator.json")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error(f"--rounds must be in [1, inf); got {args.rounds}")
    envs = candidates()
    runs: dict[str, list] = {name: [] for name in envs}
    for _ in range(args.rounds):  # interleaved: the machine's drift falls on all alike
        for name, env in envs.items():
            done = subprocess.run([sys.executable, "-c", CHILD, str(ROOT)], env=env,
                                  capture_output=True, text=True, check=True)
            runs[name].append(json.loads(done.stdout.strip().splitlines()[-1]))
    result = {"rounds": args.rounds, "allocators": {
        name: {k: statistics.median(r[k] for r in rs) for k in rs[0]}
        for name, rs in runs.items()}}
    for name, r in result["allocators"].items():
        print(f"{name:13} tolerance {r['tolerance_s']:.3f} s, map {r['map_s']:.3f} s, "
              f"spectra {r['spectra_ms']:.2f} ms; RSS {r['rss_mb']:.0f} MB, "
              f"{r['rss_idle_mb']:.0f} MB 3 s later")
    args.output.write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
