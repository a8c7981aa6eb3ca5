"""Public-server hygiene (the hostile-input issue, round 2), on a real ``vibring serve``:
secrets from the environment or a file (a command line is readable by every user), login
attempts rate-limited, the login cookie SameSite, half-sent requests dropped."""

import re
import signal
import socket
import subprocess
import sys
import time
import urllib.parse
import urllib.request

import pytest

from app.headless import free_port, wait_until_live
from app.serve.login import MAX_FAILURES
from app.serve.server import HEADER_TIMEOUT_S

pytestmark = pytest.mark.server


def _serve(argv, port, env):
    import os

    environment = {k: v for k, v in os.environ.items()
                   if k not in ("BOKEH_COOKIE_SECRET", "VIBRING_BASIC_AUTH")}
    proc = subprocess.Popen([sys.executable, "-m", "app", "serve", "--port", str(port), *argv],
                            env={**environment, **env}, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    wait_until_live(f"http://127.0.0.1:{port}/liveness", timeout=60)
    return proc


def _stop(proc) -> str:
    proc.send_signal(signal.SIGTERM)
    return proc.communicate(timeout=30)[0]


class _NoRedirect(urllib.request.HTTPRedirectHandler):
    def redirect_request(self, *args, **kwargs):
        return None


def _login(base, password):
    """POST /login; returns (status, headers)."""
    import urllib.error

    data = urllib.parse.urlencode({"username": "engineer", "password": password}).encode()
    try:
        with urllib.request.build_opener(_NoRedirect).open(base + "/login", data=data,
                                                           timeout=10) as r:
            return r.status, r.headers
    except urllib.error.HTTPError as e:
        with e:
            return e.code, e.headers


def test_login_from_the_environment_rate_limited_with_samesite_cookies(tmp_path):
    secret = tmp_path / "cookie-secret"
    secret.write_text("c" * 40 + "\n")
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    proc = _serve(["--cookie-secret-file", str(secret)], port,
                  {"VIBRING_BASIC_AUTH": "correct horse"})
    try:
        status, headers = _login(base, "correct horse")
        assert status == 302
        cookies = headers.get_all("Set-Cookie")
        user = next(c for c in cookies if c.startswith("user="))
        assert "SameSite=Lax" in user and "HttpOnly" in user
        assert "Secure" not in user  # plain http here; https adds it
        for _ in range(MAX_FAILURES):
            assert _login(base, "wrong")[0] == 302  # back to the form with the error
        status, headers = _login(base, "wrong")
        assert status == 429 and int(headers["Retry-After"]) > 0
        assert _login(base, "correct horse")[0] == 429  # blocked, whatever is guessed
        assert urllib.request.urlopen(base + "/liveness", timeout=10).status == 200
    finally:
        out = _stop(proc)
    assert "warning" not in out  # no secret was on the command line
    assert "correct horse" not in out and "c" * 40 not in out
    assert len(re.findall(r"login refused: 127\.0\.0\.1 failed 5 times", out)) == 2


def test_a_secret_on_the_command_line_is_warned_about():
    port = free_port()
    proc = _serve(["--basic-auth", "pw", "--cookie-secret", "c" * 32], port, {})
    out = _stop(proc)
    assert ("vibring: warning: --cookie-secret on the command line can be read by every user "
            "of this machine (/proc/PID/cmdline); use $BOKEH_COOKIE_SECRET or "
            "--cookie-secret-file") in out
    assert "vibring: warning: --basic-auth on the command line" in out


@pytest.mark.slow
def test_half_sent_requests_are_dropped():
    port = free_port()
    proc = _serve([], port, {})
    socks = []
    try:
        for _ in range(50):
            s = socket.create_connection(("127.0.0.1", port), timeout=5)
            s.sendall(b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n")  # never the blank line
            socks.append(s)
        time.sleep(HEADER_TIMEOUT_S + 3)
        closed = 0
        for s in socks:
            s.settimeout(2)
            try:
                closed += s.recv(1) == b""
            except (ConnectionResetError, TimeoutError):
                closed += 0
        assert closed == 50
        assert urllib.request.urlopen(f"http://127.0.0.1:{port}/liveness", timeout=10).status == 200
    finally:
        for s in socks:
            s.close()
        _stop(proc)
