"""Serving: `vibring serve`, the Dockerfile's CMD run locally (no Docker engine here)."""

import json
import os
import re
import signal
import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest

from app.headless import free_port, wait_until_live

ROOT = Path(__file__).resolve().parent.parent
DOCKERFILE = (ROOT / "Dockerfile").read_text()


def _get(url):
    with urllib.request.urlopen(url, timeout=10) as r:
        return r.status, r.read().decode()


def _vibring_executable():
    exe = Path(sys.executable).with_name("vibring")
    return str(exe) if exe.exists() else None


def _run_until_stopped(argv, port, env=None):
    proc = subprocess.Popen(argv, env={**os.environ, **(env or {})}, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        wait_until_live(f"http://127.0.0.1:{port}/liveness", timeout=60)
        status, body = _get(f"http://127.0.0.1:{port}/")
        live_status, _ = _get(f"http://127.0.0.1:{port}/liveness")
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            out, _ = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise
    return proc.returncode, status, body, live_status, out


def test_dockerfile_shape():
    assert re.search(r"^FROM python:3\.\d+-slim", DOCKERFILE, re.M)
    assert re.search(r"^USER (?!root)\w+", DOCKERFILE, re.M)
    assert re.search(r"^EXPOSE 5006$", DOCKERFILE, re.M)
    assert re.search(r"^HEALTHCHECK .*", DOCKERFILE, re.M) and "/liveness" in DOCKERFILE
    assert "VIBRING_ALLOWED_ORIGIN" in DOCKERFILE


def test_dockerfile_cmd_serves_root_and_liveness():
    cmd = json.loads(re.search(r"^CMD (\[.*\])$", DOCKERFILE, re.M).group(1))
    assert cmd[:2] == ["vibring", "serve"] and "0.0.0.0" in cmd
    exe = _vibring_executable()
    if exe is None:
        pytest.fail("the `vibring` console script is not installed beside this Python")
    port = free_port()
    cmd = [exe, *cmd[1:]]
    cmd[cmd.index("--port") + 1] = str(port)
    code, status, body, live, out = _run_until_stopped(
        cmd, port, env={"VIBRING_ALLOWED_ORIGIN": f"localhost:{port},127.0.0.1:{port}"})
    assert status == 200 and live == 200
    assert "vibring" in body and "bokeh" in body.lower()
    assert code == 0, out
    assert "Traceback" not in out


def test_serve_uses_vibring_port_and_stops_cleanly_on_sigterm():
    port = free_port()
    code, status, _, live, out = _run_until_stopped(
        [sys.executable, "-m", "app", "serve"], port, env={"VIBRING_PORT": str(port)})
    assert (status, live, code) == (200, 200, 0)
    assert f"http://127.0.0.1:{port}/" in out


@pytest.mark.browser
def test_panel_serve_of_the_module_renders_the_explorer_in_chromium(chromium, tmp_path):
    """The README's ``panel serve app/explorer.py`` serves the whole explorer (it once served
    a blank page: a relative import failed when Panel ran the file as a script)."""
    from app.headless import wait_for_render
    from vibring_core import Design, compute_spectra

    port = free_port()
    argv = [sys.executable, "-m", "panel", "serve", str(ROOT / "app" / "explorer.py"),
            "--port", str(port), "--liveness", "--allow-websocket-origin",
            f"127.0.0.1:{port}"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            cwd=tmp_path)  # not the checkout: the installed package serves
    try:
        wait_until_live(f"http://127.0.0.1:{port}/liveness", timeout=60)
        context = chromium.new_context(viewport={"width": 1280, "height": 800})
        page = context.new_page()
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.goto(f"http://127.0.0.1:{port}/explorer?kappa=0.9")
        wait_for_render(page)
        expected = compute_spectra(Design(kappa=0.9)).summary.peak_ft_db
        assert page.locator("#peak-ft").inner_text() == f"Peak FT: {expected:.2f} dB"
        assert errors == []
        context.close()
    finally:
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=20)
    assert "ImportError" not in out and "Traceback" not in out, out


@pytest.mark.parametrize("argv,pattern", [
    (["serve", "--port", "0"], r"port must be in \[1, 65535\]; got 0"),
    (["serve", "--port", "x"], r"--port: must be an integer in \[1, 65535\]; got 'x'"),
    (["serve", "--num-procs", "0"], r"num_procs must be in \[1, inf\); got 0"),
])
def test_serve_bad_options(argv, pattern):
    proc = subprocess.run([sys.executable, "-m", "app", *argv], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2
    assert re.search(pattern, proc.stderr) and "Traceback" not in proc.stderr


def test_invalid_vibring_port_environment_is_a_clear_error():
    proc = subprocess.run([sys.executable, "-m", "app", "serve"], capture_output=True,
                          text=True, timeout=60, env={**os.environ, "VIBRING_PORT": "abc"})
    assert proc.returncode == 2
    assert "VIBRING_PORT must be an integer in [1, 65535]; got 'abc'" in proc.stderr


@pytest.mark.parametrize("size,pattern", [
    ({"width": 100}, r"width must be in \[320, 8000\] px; got 100"),
    ({"height": 9000}, r"height must be in \[320, 8000\] px; got 9000"),
])
def test_snapshot_size_validation(tmp_path, size, pattern):
    from app.snapshot import snapshot
    from vibring_core import Design

    with pytest.raises(ValueError, match=pattern):
        snapshot(Design(), str(tmp_path), **size)
    assert not any(tmp_path.iterdir()), "nothing is written for a rejected size"


def test_snapshot_rejects_an_invalid_design_before_starting_a_browser(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "app", "snapshot", "--output",
                           str(tmp_path), "--f-min", "5e4"], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2 and "f_min must be less than f_max" in proc.stderr
    assert not any(tmp_path.iterdir())
