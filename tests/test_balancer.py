"""The explorer on every core: nginx with the shipped recipe (docs/deploy/nginx.conf) in front
of two `vibring serve` processes, all started for real, and Chromium through it.

A page is two requests, the page (which builds its session) and its websocket; the recipe
sends both to the same backend (a cookie naming the backend), spreads new visitors with
least_conn, and ignores a crafted cookie."""

import os
import re
import time
import urllib.request
from pathlib import Path

import pytest
from browser_support import REQUIRE, kappa_key_is_answered

from app.serve.deploy import balanced_explorer, nginx_path, render_recipe
from app.headless import wait_for_render

#: nginx in front of two real backends.
pytestmark = [pytest.mark.balancer, pytest.mark.server]


def _require_nginx():
    if os.path.exists(nginx_path()):
        return
    if REQUIRE:  # CI installs it (.ci/run): missing there is a failure, not a skip
        pytest.fail(f"VIBRING_REQUIRE_BROWSER is set but nginx is missing at {nginx_path()}")
    pytest.skip("nginx is not installed (apt-get install nginx-light)")


@pytest.fixture(scope="module")
def balanced(tmp_path_factory):
    _require_nginx()
    with balanced_explorer(workdir=str(tmp_path_factory.mktemp("balanced"))) as running:
        yield running


def test_the_recipe_is_rendered_for_other_ports_or_refused(tmp_path):
    text = render_recipe(9000, [9001, 9002], tmp_path)
    assert "listen 127.0.0.1:9000;" in text and "127.0.0.1:500" not in text
    assert text.count("127.0.0.1:9001") == 4 and text.count("127.0.0.1:9002") == 4
    with pytest.raises(ValueError, match=r"^backends: the recipe lists 2; got 3$"):
        render_recipe(9000, [1, 2, 3], tmp_path)


def _routed(access_log: Path, uri: str) -> list[tuple[str, str, str]]:
    """``(status, upstream, cookie)`` of each request for ``uri`` in the access log."""
    out = []
    for line in access_log.read_text().splitlines():
        m = re.fullmatch(r"GET (\S+) (\d+) up=(\S*) cookie=(\S*)", line)
        if m and m.group(1) == uri:
            out.append(m.group(2, 3, 4))
    return out


def test_two_users_through_nginx_each_stay_on_their_backend(chromium, balanced):
    """Two visitors (two browsers' cookies): the pages land on the two backends (least_conn:
    the first one's websocket keeps its backend busy), each page's websocket goes where its
    page was built (one session per page, none built twice), and the explorer works through
    the proxy (a κ key press answers)."""

    url, backends, access_log, logs = (balanced.url, balanced.ports, balanced.access_log,
                                       balanced.backend_logs)
    contexts = []
    for _ in range(2):
        context = chromium.new_context(viewport={"width": 1600, "height": 1000})
        page = context.new_page()
        page.goto(url + "/")
        wait_for_render(page)
        kappa_key_is_answered(page)
        cookie = {c["name"]: c["value"] for c in context.cookies()}["vibring_backend"]
        contexts.append((context, cookie))
    pages = _routed(access_log, "/")
    assert [status for status, _, _ in pages] == ["200", "200"], pages
    assert sorted(up for _, up, _ in pages) == sorted(f"127.0.0.1:{p}" for p in backends)
    assert [cookie for _, cookie in contexts] == [up for _, up, _ in pages]
    for context, _ in contexts:
        context.close()  # the websockets' log lines are written when they close
    deadline = time.monotonic() + 15
    while len(_routed(access_log, "/ws")) < 2 and time.monotonic() < deadline:
        time.sleep(0.2)
    sockets = _routed(access_log, "/ws")
    assert len(sockets) == 2, sockets
    for status, upstream, cookie in sockets:
        assert status == "101" and upstream == cookie, sockets  # sticky
    assert sorted(up for _, up, _ in sockets) == sorted(up for _, up, _ in pages)
    for log in logs:  # one session built on each backend, not one more for a stray socket
        opened = re.findall(r"session opened \(\d+ open[;)]", log.read_text())
        assert len(opened) == 1, (log.name, opened)


def test_a_crafted_backend_cookie_cannot_send_nginx_elsewhere(balanced):
    """Only the listed backends are routed to by cookie: anything else goes to the pool."""
    url, backends, access_log = balanced.url, balanced.ports, balanced.access_log
    for value in ("10.0.0.1:80", "127.0.0.1:22", "vibring_pool"):
        request = urllib.request.Request(url + "/liveness",
                                         headers={"Cookie": f"vibring_backend={value}"})
        with urllib.request.urlopen(request, timeout=10) as r:
            assert r.status == 200
            assert re.fullmatch(r"vibring_backend=127\.0\.0\.1:(\d+); Path=/; Max-Age=300; "
                                r"HttpOnly; SameSite=Lax", r.headers["Set-Cookie"])
    routed = _routed(access_log, "/liveness")[-3:]
    assert [up in {f"127.0.0.1:{p}" for p in backends} for _, up, _ in routed] == [True] * 3


def test_the_recipe_refuses_component_urls_of_other_modules_itself(balanced):
    """nginx answers a ``/components`` URL naming any module but Panel's with 404 itself: it
    never reaches a backend (nor is retried on the next one)."""
    import urllib.error

    url, procs, access_log = balanced.url, balanced.backends, balanced.access_log
    for path in ("/components/app.__main__/x/y/z", "/components/this/x/y/z"):
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(url + path, timeout=10)
        refused.value.close()
        assert refused.value.code == 404
        deadline = time.monotonic() + 5  # (nginx logs a request once it has answered it)
        while not _routed(access_log, path) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert [(status, up) for status, up, _ in _routed(access_log, path)] == [("404", "-")]
    # the explorer's own components' scripts (its sliders') pass to a backend
    with urllib.request.urlopen(url + "/components/app.ui.slider/NumberSlider/_bundle_path/"
                                      "slider.js", timeout=10) as r:
        assert r.status == 200 and b"export function render" in r.read()
    assert all(p.poll() is None for p in procs)


def _get_with_cookie(url, backend, timeout=30):
    request = urllib.request.Request(url, headers={"Cookie": f"vibring_backend={backend}"})
    started = time.monotonic()
    with urllib.request.urlopen(request, timeout=timeout) as r:
        r.read()
        return r.status, r.headers["Set-Cookie"], time.monotonic() - started


def test_a_visitor_whose_backend_has_gone_gets_a_live_one(tmp_path):
    """``kill -9`` of the backend a cookie names: reloads got 502 for up to 5 minutes; now the
    page comes from the other backend and the cookie names it."""
    import signal

    _require_nginx()
    with balanced_explorer(workdir=str(tmp_path)) as running:
        dead, live = running.ports
        running.backends[0].send_signal(signal.SIGKILL)
        running.backends[0].wait(timeout=10)
        status, cookie, _ = _get_with_cookie(running.url + "/", f"127.0.0.1:{dead}")
        assert status == 200
        assert cookie.startswith(f"vibring_backend=127.0.0.1:{live};"), cookie
        status, cookie, _ = _get_with_cookie(running.url + "/liveness", f"127.0.0.1:{dead}")
        assert status == 200 and f"127.0.0.1:{live}" in cookie


def test_a_stopped_backend_gives_way_to_the_other_within_the_page_timeout(tmp_path):
    """``kill -STOP``: 2 of 4 new visitors hung over 15 s; now a page load that the stopped
    backend does not answer in 10 s is served by the other."""
    import signal

    _require_nginx()
    with balanced_explorer(workdir=str(tmp_path)) as running:
        stopped, live = running.ports
        running.backends[0].send_signal(signal.SIGSTOP)
        try:
            status, cookie, seconds = _get_with_cookie(running.url + "/",
                                                       f"127.0.0.1:{stopped}")
        finally:
            running.backends[0].send_signal(signal.SIGCONT)
        assert status == 200 and cookie.startswith(f"vibring_backend=127.0.0.1:{live};")
        assert seconds < 14, seconds
