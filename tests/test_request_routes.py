"""No request imports or runs code (the hostile-input issue's critical finding).

Panel's ``/components/<module>/...`` route imports the module a URL names; before the fix,
``GET /components/app.__main__/x/y/z`` ran ``vibring serve`` again inside the server, which
exited 3. These start a real ``vibring serve`` and send the GETs over real sockets."""

import importlib
import signal
import subprocess
import sys
import urllib.request

import pytest

from app.headless import free_port
from app.serve.resource_routes import allowed_module
from test_server import _serve, _status

pytestmark = pytest.mark.server

#: A file Panel's bootstrap template lists as its own (``_css``): a component file the
#: route must still serve.
PANEL_FILE = "/components/panel.template.bootstrap/BootstrapTemplate/_css/bootstrap.css"
HOSTILE = ["/components/app.__main__/x/y/z", "/components/this/x/y/z",
           "/components/app.cli/main/x/y", "/components/antigravity/x/y/z",
           "/components/panel.nonexistent_module/x/y/z",
           "/components/panel.template.bootstrap/BootstrapTemplate/_css/../../../../etc/passwd",
           # the explorer's own components serve their script and nothing else
           "/components/app.ui.slider/NumberSlider/_bundle_path/../state.py",
           "/components/app.ui.slider/NumberSlider/_bundle_path/slider.py",
           "/components/app.ui.slider/NumberSlider/__init__/x",
           "/components/app.ui.state/DesignState/_bundle_path/state.py",
           "/components/app.ui/slider/_bundle_path/slider.js"]
#: The slider's script, as its page loads it (:attr:`app.ui.slider.NumberSlider._bundle`).
SLIDER_SCRIPT = "/components/app.ui.slider/NumberSlider/_bundle_path/slider.js"


def _stop(proc):
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=30)
    return out


def test_importing_the_command_line_module_runs_nothing():
    """``app.__main__`` is guarded: importing it (as the route did) returns, running nothing."""
    proc = subprocess.run([sys.executable, "-c", "import app.__main__; print('imported')"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == "imported", proc.stderr


@pytest.mark.parametrize("module,allowed", [
    ("panel.template.bootstrap", True), ("app.__main__", False), ("this", False),
    ("panelist", False), ("panel.surely_not_a_module", False), ("", False),
    ("app.ui.slider", True), ("app.ui.viewport", True), ("app.ui", False),
    ("app.ui.state", False), ("app.ui.slider.x", False), ("app", False)])
def test_only_imported_panel_modules_are_allowed(module, allowed):
    importlib.import_module("panel.template.bootstrap")
    assert allowed_module(module) is allowed


def test_no_get_imports_a_module_or_stops_the_server():
    port = free_port()
    proc = _serve([], port)
    base = f"http://127.0.0.1:{port}"
    try:
        for path in HOSTILE:
            assert _status(base + path)[0] in (403, 404), path
            assert proc.poll() is None, f"the server exited after GET {path}"
        with urllib.request.urlopen(base + PANEL_FILE, timeout=10) as r:
            assert r.status == 200 and b"{" in r.read()  # a CSS file, served
        with urllib.request.urlopen(base + SLIDER_SCRIPT, timeout=10) as r:
            assert r.status == 200 and b"export function render" in r.read()
        assert _status(base + "/liveness")[0] == 200
        assert _status(base + "/")[0] == 200
    finally:
        out = _stop(proc)
    assert "Beautiful is better than ugly" not in out  # `this` was never imported
    assert "Address already in use" not in out and "Traceback" not in out


def test_components_are_behind_the_login_when_one_is_set():
    port = free_port()
    proc = _serve(["--basic-auth", "correct horse", "--cookie-secret", "c" * 32], port)
    base = f"http://127.0.0.1:{port}"
    try:
        status, headers = _status(base + PANEL_FILE)
        assert status == 302 and "login" in headers["Location"]
        assert _status(base + "/components/app.__main__/x/y/z")[0] in (302, 404)
        assert proc.poll() is None
    finally:
        _stop(proc)
