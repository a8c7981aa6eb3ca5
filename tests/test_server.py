"""Serving: `vibring serve`, the Dockerfile's CMD run locally (no Docker engine here)."""

import json
import os
import re
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import panel as pn
import pytest

from app.headless import free_port, wait_until_live

#: Each test here starts a real server, or runs beside tests that do.
pytestmark = pytest.mark.server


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
    assert re.search(r"^ARG BASE_IMAGE=python:3\.\d+-slim@sha256:[0-9a-f]{64}$", DOCKERFILE,
                     re.M), "the base image is pinned by digest"
    assert re.search(r"^FROM \$\{BASE_IMAGE\}$", DOCKERFILE, re.M)
    assert "COPY .ci/constraints.txt" in DOCKERFILE and "pip install -c constraints.txt" in (
        DOCKERFILE), "installed from the lock file"
    ignored = (ROOT / ".dockerignore").read_text().split()
    assert {".git", "tests", ".venv*"} <= set(ignored)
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
    assert "--port" not in cmd, "the port comes from $VIBRING_PORT, as the HEALTHCHECK reads it"
    port = free_port()
    cmd = [exe, *cmd[1:]]
    code, status, body, live, out = _run_until_stopped(
        cmd, port, env={"VIBRING_PORT": str(port),
                        "VIBRING_ALLOWED_ORIGIN": f"localhost:{port},127.0.0.1:{port}"})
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


@pytest.mark.parametrize("given, runs_on", [(None, "malloc"), ("pymalloc", "pymalloc")])
def test_serve_runs_on_a_c_allocator_unless_told_otherwise(given, runs_on):
    """`vibring serve` runs again as itself (the same process) on ``PYTHONMALLOC=malloc``
    with jemalloc preloaded where it is installed (.ci/run and the Dockerfile install it;
    elsewhere glibc's malloc), whose freed memory goes back to the system; an operator's own
    choice is kept as it is."""
    import ctypes.util

    installed = ctypes.util.find_library("jemalloc") is not None
    port = free_port()
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONMALLOC", "LD_PRELOAD", "MALLOC_CONF")}
    env["VIBRING_PORT"] = str(port)
    if given:
        env["PYTHONMALLOC"] = given
    proc = subprocess.Popen([sys.executable, "-m", "app", "serve"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        wait_until_live(f"http://127.0.0.1:{port}/liveness", timeout=60)
        environ = Path(f"/proc/{proc.pid}/environ").read_bytes().split(b"\0")
        maps = Path(f"/proc/{proc.pid}/maps").read_text()
        assert f"PYTHONMALLOC={runs_on}".encode() in environ
        assert ("libjemalloc" in maps) is (given is None and installed), (
            "jemalloc is loaded where installed, unless told otherwise")
        assert _get(f"http://127.0.0.1:{port}/liveness")[0] == 200
    finally:
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=20)
    assert proc.returncode == 0, out
    assert out.count("vibring explorer on") == 1, "one server, started once"


@pytest.mark.parametrize("environ, jemalloc, expected", [
    ({}, "libjemalloc.so.2", {"PYTHONMALLOC": "malloc", "LD_PRELOAD": "libjemalloc.so.2",
                              "MALLOC_CONF": "background_thread:true,dirty_decay_ms:1000,"
                                             "muzzy_decay_ms:0,oversize_threshold:0"}),
    ({}, None, {"PYTHONMALLOC": "malloc"}),
    ({"LD_PRELOAD": "libfoo.so", "MALLOC_CONF": "narenas:2"}, "libjemalloc.so.2",
     {"PYTHONMALLOC": "malloc", "LD_PRELOAD": "libfoo.so libjemalloc.so.2",
      "MALLOC_CONF": "narenas:2"}),
    ({"PYTHONMALLOC": "pymalloc"}, "libjemalloc.so.2", None),
])
def test_server_environment(environ, jemalloc, expected):
    from app.cli import server_environment

    env = server_environment(environ, jemalloc)
    assert env == (None if expected is None else {**environ, **expected})


def test_the_installed_jemalloc_takes_the_servers_settings():
    """Each of ``JEMALLOC_CONF``'s pairs is one this jemalloc knows (an unknown one is only
    warned about on stderr, and the allocator would run without it)."""
    import ctypes.util

    from app.cli.serving import JEMALLOC_CONF

    library = ctypes.util.find_library("jemalloc")
    if library is None:
        pytest.skip("jemalloc is not installed here (the server then runs on glibc's malloc)")
    done = subprocess.run([sys.executable, "-c", "import numpy; numpy.ones(3_000_000).sum()"],
                          env={**os.environ, "PYTHONMALLOC": "malloc", "LD_PRELOAD": library,
                               "MALLOC_CONF": JEMALLOC_CONF},
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and "jemalloc" not in done.stderr, done.stderr


@pytest.mark.browser
def test_panel_serve_of_the_module_renders_the_explorer_in_chromium(chromium, tmp_path):
    """``panel serve app/ui/page.py`` (docs/explorer.md) serves the whole explorer (it once served
    a blank page: a relative import failed when Panel ran the file as a script)."""
    from app.headless import wait_for_render
    from vibring_core import Design, compute_spectra

    port = free_port()
    argv = [sys.executable, "-m", "panel", "serve", str(ROOT / "app" / "ui" / "page.py"),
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
        page.goto(f"http://127.0.0.1:{port}/page?kappa=0.9")
        wait_for_render(page)
        expected = compute_spectra(Design(kappa=0.9)).summary.peak_ft_db
        assert page.locator("#peak-ft").inner_text() == f"Peak FT: {expected:.2f} dB"
        # the sliders drawn from their script file (Panel's own /components route)
        assert page.get_by_role("slider").count() >= 9
        assert errors == []
        context.close()
    finally:
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=20)
    assert "ImportError" not in out and "Traceback" not in out, out


@pytest.mark.parametrize("argv,pattern", [
    (["serve", "--port", "0"], r"port must be in \[1, 65535\]; got 0"),
    (["serve", "--port", "x"], r"--port: must be an integer in \[1, 65535\]; got 'x'"),
    (["serve", "--num-procs", "0"], r"--num-procs: must be an integer in \[1, \d+\]; got '0'"),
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


def _serve(argv, port, env=None):
    proc = subprocess.Popen([sys.executable, "-m", "app", "serve", "--port", str(port), *argv],
                            env={**os.environ, **(env or {})}, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    wait_until_live(f"http://127.0.0.1:{port}/liveness", timeout=60)
    return proc


def _status(url):
    import urllib.error

    class NoRedirect(urllib.request.HTTPRedirectHandler):
        def redirect_request(self, *args, **kwargs):
            return None

    try:
        with urllib.request.build_opener(NoRedirect).open(url, timeout=30) as r:
            return r.status, r.headers
    except urllib.error.HTTPError as e:
        with e:  # its socket closed here, not left to the collector
            return e.code, e.headers


@pytest.mark.server
def test_a_server_process_freezes_its_own_objects_and_collects_closed_sessions():
    """``vibring serve`` freezes what it imported as it starts (no collection walks it again)
    and runs the full collections itself: two protocol sessions opened and closed are each
    collected, each collection a session's objects, not the server's ~160 000."""
    import asyncio
    import concurrent.futures

    from bokeh.client import pull_session

    import app.ui.explorer  # noqa: F401  (the page's component types, for the client)

    def visit(url):
        """A protocol session opened and closed, on a loop of its own (Playwright may own
        this thread's)."""
        asyncio.set_event_loop(asyncio.new_event_loop())
        session = pull_session(url=url)
        roots = len(session.document.roots)
        session.close()
        return roots

    port = free_port()
    proc = _serve([], port)
    try:
        with concurrent.futures.ThreadPoolExecutor(1) as pool:
            for _ in range(2):
                assert pool.submit(visit, f"http://127.0.0.1:{port}/").result(timeout=60)
        time.sleep(5.0)  # the last close's collection (no session open) within ~2 s
    finally:
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=20)
    frozen = re.search(r"full collections are the server's own: (\d+) objects frozen", out)
    assert frozen and int(frozen.group(1)) > 100_000, out
    freed = [int(n) for n in re.findall(r"closed sessions collected \([^)]*\): (\d+) objects "
                                        r"freed", out)]
    assert freed and sum(freed) > 2 * 5_000, out  # each session's own objects
    assert all(n < 100_000 for n in freed), freed  # never the server's frozen ones again


def test_signed_session_ids_refuse_a_forged_session():
    port = free_port()
    proc = _serve(["--session-ids", "signed"], port, {"BOKEH_SECRET_KEY": "s" * 44})
    try:
        assert _status(f"http://127.0.0.1:{port}/")[0] == 200
        assert _status(f"http://127.0.0.1:{port}/?bokeh-session-id=forged")[0] == 403
        assert _status(f"http://127.0.0.1:{port}/liveness")[0] == 200
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=20)


def test_basic_auth_sends_a_visitor_to_the_login_page():
    port = free_port()
    proc = _serve(["--basic-auth", "correct horse", "--cookie-secret", "c" * 32], port)
    try:
        status, headers = _status(f"http://127.0.0.1:{port}/")
        assert status == 302 and "login" in headers["Location"]
        assert _status(f"http://127.0.0.1:{port}/liveness")[0] == 200
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=20)


@pytest.mark.parametrize("argv,env,pattern", [
    (["--session-ids", "signed"], {"BOKEH_SECRET_KEY": ""},
     r"--session-ids signed needs BOKEH_SECRET_KEY set to a secret of at least 32 characters"),
    (["--basic-auth", "pw"], {}, r"--basic-auth and --oauth-provider need --cookie-secret"),
    (["--oauth-provider", "github", "--cookie-secret", "x" * 32], {},
     r"--oauth-provider needs --oauth-key and --oauth-secret"),
])
def test_public_deployment_options_are_checked(argv, env, pattern):
    environment = {k: v for k, v in os.environ.items() if k != "BOKEH_COOKIE_SECRET"}
    proc = subprocess.run([sys.executable, "-m", "app", "serve", *argv], capture_output=True,
                          text=True, timeout=60, env={**environment, **env})
    assert proc.returncode == 2
    assert re.search(pattern, proc.stderr) and "Traceback" not in proc.stderr


def test_dockerfile_healthcheck_probes_the_port_the_cmd_listens_on():
    """Run the image's CMD and HEALTHCHECK locally with a non-default $VIBRING_PORT: a working
    container reports healthy (the CMD once hard-coded 5006 while the check read the
    variable)."""
    cmd = json.loads(re.search(r"^CMD (\[.*\])$", DOCKERFILE, re.M).group(1))
    check = json.loads(re.search(r"^\s+CMD (\[.*\])$", DOCKERFILE, re.M).group(1))
    exe = _vibring_executable()
    port = free_port()
    env = {**os.environ, "VIBRING_PORT": str(port),
           "VIBRING_ALLOWED_ORIGIN": f"127.0.0.1:{port}"}
    proc = subprocess.Popen([exe, *cmd[1:]], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        wait_until_live(f"http://127.0.0.1:{port}/liveness", timeout=60)
        probe = subprocess.run([sys.executable if check[0] == "python" else check[0],
                                *check[1:]], env=env, capture_output=True, text=True, timeout=30)
        assert probe.returncode == 0, probe.stderr
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=20)


def _validation_issues(models) -> tuple[list, list]:
    """Bokeh's integrity checks of ``models``: the errors and the warnings it would log."""
    from bokeh.core.validation.check import check_integrity, is_silenced
    from bokeh.core.validation.warnings import Warning as BokehWarning

    issues = check_integrity(models)
    return issues.error, [w for w in issues.warning
                          if not is_silenced(BokehWarning.get_by_code(w.code))]


def test_the_served_page_passes_bokehs_validation():
    """The server no longer has Bokeh validate every page it builds (a walk over all its
    models on each join); this is that validation, done here: no error and no warning Bokeh
    would log, on the page as a browser receives it."""
    from app.headless import served_explorer
    from websocket_support import protocol_page

    seen = {}

    def body(session, loop):
        started = time.monotonic()

        def whole():  # what follows the first paint has come
            if len(session.document.models) > 300 or time.monotonic() - started > 30:
                seen["models"] = list(session.document.models)
                session.close()
            else:
                loop.call_later(0.1, whole)

        whole()

    with served_explorer() as url:
        protocol_page(url, body, painted=True)
    assert len(seen["models"]) > 300  # the whole page, not an empty document
    assert _validation_issues(seen["models"]) == ([], [])


@pytest.mark.parametrize("query", [{"shunt": "resonant", "shunt_tuning": "manual"},
                                   {"shunt": "negative_capacitance"}, {"kappa": "2"}])
def test_other_pages_pass_bokehs_validation(query):
    """Links that show other controls (the circuit values, an error line) build valid
    models too."""
    from bokeh.document import Document

    from app.ui.explorer import Explorer

    doc = Document()
    pn.Column(Explorer(query=query)).server_doc(doc)
    assert len(doc.models) > 300
    assert _validation_issues(list(doc.models)) == ([], [])


@pytest.mark.parametrize("environ, skipped", [({}, True), ({"BOKEH_VALIDATE_DOC": "true"}, False)])
def test_document_validation_is_skipped_unless_the_operator_asks(environ, skipped, monkeypatch):
    from bokeh.settings import settings

    from app.serve.server import skip_document_validation

    monkeypatch.delenv("BOKEH_VALIDATE_DOC", raising=False)
    settings.perform_document_validation.unset_value()
    try:
        assert skip_document_validation(environ) is skipped
        # off, or Bokeh's default (on) kept
        assert settings.perform_document_validation() is not skipped
    finally:
        skip_document_validation({})  # as every server started in this process leaves it
