"""Faults are said, in a real browser: a page whose server dies says so and stops offering
inputs beside stale results; a card opened while another thread builds a page gets its
controls (it used to lose them to a thread race) without holding up the server."""

import signal
import subprocess
import sys
import time

import pytest
from browser_support import kappa_key_is_answered

from app.headless import free_port, wait_for_render, wait_until_live

pytestmark = pytest.mark.browser


def test_a_page_whose_server_dies_says_so(chromium):
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "app", "serve", "--port", str(port)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    context = chromium.new_context(viewport={"width": 1280, "height": 800})
    try:
        wait_until_live(f"http://127.0.0.1:{port}/liveness", timeout=60)
        page = context.new_page()
        page.goto(f"http://127.0.0.1:{port}/")
        wait_for_render(page)
        assert page.locator("#vr-lost").count() == 0
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        notice = page.get_by_role("alertdialog", name="The explorer lost its server")
        notice.wait_for(timeout=15_000)
        assert "may not match the inputs" in notice.inner_text()
        box = page.locator("#vr-lost").bounding_box()
        assert (box["width"], box["height"]) == (1280, 800)  # the whole page is covered
        # Nothing under it can be clicked: the element at the slider's place is the notice.
        covered = page.evaluate("() => document.elementFromPoint(150, 300).closest('#vr-lost')"
                                " !== null")
        assert covered
        assert page.get_by_role("button", name="Reload the page").is_visible()
    finally:
        context.close()
        if proc.poll() is None:
            proc.kill()


@pytest.mark.slow
def test_a_page_on_a_ten_kilobyte_link_keeps_its_server(chromium):
    """10 kB/s on the socket: the page loaded at 19 s and its socket was closed for a ping
    timeout at 35 s (the ping queued behind the 348 kB document). Compressed, it is answered
    at 50 s and still works."""
    from slow_link import slow_link

    port = free_port()
    with slow_link(port, rate=10_000) as proxy:
        proc = subprocess.Popen([sys.executable, "-m", "app", "serve", "--port", str(port),
                                 "--allow-websocket-origin", f"127.0.0.1:{proxy}"],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        context = chromium.new_context(viewport={"width": 1280, "height": 800})
        try:
            wait_until_live(f"http://127.0.0.1:{port}/liveness", timeout=60)
            page = context.new_page()
            started = time.monotonic()
            page.goto(f"http://127.0.0.1:{proxy}/", timeout=60_000)
            wait_for_render(page, timeout_ms=60_000)
            loaded = time.monotonic() - started
            time.sleep(max(0.0, 50 - (time.monotonic() - started)))
            assert page.locator("#vr-lost").count() == 0, "the socket was closed"
            kappa_key_is_answered(page, timeout_ms=30_000)
        finally:
            context.close()
            proc.send_signal(signal.SIGTERM)
            out, _ = proc.communicate(timeout=30)
    assert loaded < 30, loaded
    assert "ping" not in out.lower(), out


#: Every text and input value on the page, shadow roots included.
_ALL_TEXT = """() => { const out = []; const walk = (root) => {
  for (const el of root.querySelectorAll('*')) {
    if (el.shadowRoot) walk(el.shadowRoot);
    if (el.tagName === 'INPUT') out.push(el.value || '');
  }
  out.push(root.textContent || ''); };
  walk(document); return out.join('\\n'); }"""


def test_a_link_out_of_range_never_shows_nan_while_loading(chromium, explorer_url):
    """``?link_angle=0`` is refused beside its control; no text or box of the page reads NaN at
    any moment from the first paint on (sampled every 10 ms)."""
    context = chromium.new_context(viewport={"width": 1600, "height": 1000})
    try:
        page = context.new_page()
        page.goto(explorer_url + "/?link_angle=0", wait_until="commit")
        seen, deadline = [], time.monotonic() + 20
        while time.monotonic() < deadline:
            text = page.evaluate(_ALL_TEXT)
            seen += [line for line in text.splitlines() if "NaN" in line]
            if "link_angle must be in [0.1, 89.9]; got 0" in text:
                break
            time.sleep(0.01)
        wait_for_render(page)
        seen += [line for line in page.evaluate(_ALL_TEXT).splitlines() if "NaN" in line]
        assert seen == []
        assert "got 0" in page.evaluate(_ALL_TEXT)
    finally:
        context.close()
