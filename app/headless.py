"""Headless Chromium (Debian's package, never a downloaded browser) and a served explorer.

Not part of the explorer's runtime: only ``vibring snapshot``, the benchmarks and the tests
import this module (Playwright is an optional dependency, the ``test`` extra).
"""

from __future__ import annotations

import contextlib
import os
import socket
import time
import urllib.request

CHROMIUM_ENV = "VIBRING_CHROMIUM"
DEFAULT_CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-quic", "--no-first-run", "--disable-component-update",
                 "--disable-sync", "--font-render-hinting=none", "--hide-scrollbars"]


def chromium_path() -> str:
    """Path of the Chromium binary: ``$VIBRING_CHROMIUM`` or ``/usr/bin/chromium``."""
    return os.environ.get(CHROMIUM_ENV, DEFAULT_CHROMIUM)


def launch(playwright):
    """Launch headless Chromium with the flags this machine needs."""
    path = chromium_path()
    if not os.path.exists(path):
        raise FileNotFoundError(f"Chromium not found at {path}; install Debian's chromium "
                                f"package or set {CHROMIUM_ENV}")
    return playwright.chromium.launch(executable_path=path, args=CHROMIUM_ARGS)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_until_live(url: str, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while True:
        try:
            with urllib.request.urlopen(url, timeout=2) as r:
                if r.status == 200:
                    return
        except OSError:
            pass
        if time.monotonic() > deadline:
            raise TimeoutError(f"{url} did not answer within {timeout:g} s")
        time.sleep(0.1)


@contextlib.contextmanager
def served_explorer(port: int | None = None, **options):
    """Serve the explorer in a background thread; yields its base URL. ``options`` go to
    :func:`app.serve.server.make_server`."""
    from app.serve.server import make_server

    port = port or free_port()
    # Tests, snapshots and benchmarks open many pages from one address in a few seconds.
    from app.serve.config import ServerConfig

    options.setdefault("config", ServerConfig(max_builds_per_client=10_000))
    server = make_server(port, threaded=True, **options)
    try:
        wait_until_live(f"http://127.0.0.1:{port}/liveness")
        yield f"http://127.0.0.1:{port}"
    finally:
        from app.serve import sessions

        left = sessions.open_on(server.asyncio_loop)  # (Panel's thread: its public loop)
        server.stop()
        server.join(timeout=10)
        forget_sessions(left)


def forget_sessions(session_ids) -> None:
    """A stopped server does not close the sessions it still had: count them closed, so
    that the process's next server (tests, snapshots) starts from its true count (the
    closed-session collections go by it)."""
    from app.serve import sessions

    for session_id in session_ids:
        sessions.closed(session_id)


def wait_for_render(page, timeout_ms: int = 30_000, whole_page: bool = True) -> None:
    """Wait until the headline, all five plots and the design map are drawn and the page has
    reported its width (the layout that follows from it is done); with ``whole_page``, also
    until what follows the first paint has come (the sensitivities), the accessibility pass
    has run and the file chooser is guarded. ``whole_page=False`` waits only for what pages
    of earlier revisions have too (benchmarks compare them)."""
    page.wait_for_selector("#peak-ft", timeout=timeout_ms)
    rest = ("&& Bokeh.documents[0].get_model_by_name('plot_sensitivity') !== null"
            if whole_page else "")
    page.wait_for_function(
        "() => window.Bokeh && Bokeh.documents.length > 0 && "
        f"Bokeh.documents[0].get_model_by_name('plot_stiffness') !== null {rest}",
        timeout=timeout_ms)
    page.wait_for_function(
        "() => document.documentElement.hasAttribute('data-vibring-width')",
        timeout=timeout_ms)
    if whole_page:
        page.wait_for_function(
            "() => document.documentElement.hasAttribute('data-vibring-accessible') && "
            "document.documentElement.hasAttribute('data-vibring-guarded')", timeout=timeout_ms)
    # The design map is computed after the first paint (a next-tick job), and follows it:
    # wait for its image (or its boxes hidden: a ring as built has no map).
    page.wait_for_function(
        "() => { const d = Bokeh.documents[0], m = d.get_model_by_name('source_map');"
        " const boxes = [...d.all_models].filter(b => b.name === 'design_map');"
        " return (m !== null && m.tags.includes('final')) ||"
        " (boxes.length > 0 && boxes.every(b => !b.visible)) }",
        timeout=timeout_ms)
    page.wait_for_timeout(400)  # one paint after the last layout
