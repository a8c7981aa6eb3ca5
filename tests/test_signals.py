"""Clean shutdown with real signals (the hostile-input issue, round 2): a signal mid-write
leaves no temporary beside the target, and ``serve --num-procs`` children end with the
parent (three were still answering ``/liveness`` 30 s after its SIGTERM)."""

import os
import signal
import subprocess
import sys
import time
import urllib.request

import psutil
import pytest

from app.headless import free_port, wait_until_live

pytestmark = pytest.mark.server


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_signal_mid_write_leaves_no_temporary(tmp_path, signum):
    """The signal lands while the sweep's CSV is being written. A write can finish between
    the moment it is seen and the signal (seen once in a full run): then the sweep is run
    again, larger, up to three times; one of them must be interrupted."""
    target = tmp_path / "sweep.csv"
    for size in (400, 800, 1200):
        proc = subprocess.Popen([sys.executable, "-m", "app", "sweep", "--kappa",
                                 f"0.1:0.9:{size}", "--alpha", f"0:0.5:{size}", "--output",
                                 str(target)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:  # until it is writing
            if any(p.name.startswith(".vibring-") and p.stat().st_size > 0
                   for p in tmp_path.iterdir()):
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the sweep ended before it was seen writing"
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=120)
        if proc.returncode == 0:  # it finished first: the whole target, no temporary
            assert [p.name for p in tmp_path.iterdir()] == ["sweep.csv"]
            target.unlink()
            continue
        assert proc.returncode == (130 if signum == signal.SIGINT else 128 + signum), err
        assert list(tmp_path.iterdir()) == [], "a temporary (or a partial target) was left"
        assert "Traceback" not in err
        return
    pytest.fail("every sweep finished its write before the signal reached it")


def _is_python(process) -> bool:
    try:
        return process.name().startswith("python")
    except psutil.NoSuchProcess:  # a helper that has ended meanwhile
        return False


def test_num_procs_children_end_with_the_parent():
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "app", "serve", "--port", str(port),
                             "--num-procs", "2"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env={**os.environ, "PYTHONMALLOC":
                                                            "malloc"})
    children = []
    try:
        wait_until_live(f"http://127.0.0.1:{port}/liveness", timeout=90)
        # the two worker processes (a child may run a helper for a moment, such as the
        # ``ldconfig`` that looking up a C library starts: not a worker)
        children = [c for c in psutil.Process(proc.pid).children(recursive=True)
                    if _is_python(c)]
        assert len(children) == 2
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
        gone, alive = psutil.wait_procs(children, timeout=20)
        assert alive == [], f"{len(alive)} children outlived the parent"
        with pytest.raises(OSError):
            urllib.request.urlopen(f"http://127.0.0.1:{port}/liveness", timeout=2)
    finally:
        for p in [*children, psutil.Process(proc.pid)] if proc.poll() is None else children:
            try:
                p.kill()
            except psutil.NoSuchProcess:
                pass
        proc.wait(timeout=30)
