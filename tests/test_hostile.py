"""Hostile input gets nowhere, in a real browser: links that try to run script, values sent
straight through the websocket, over-long and odd links."""

import urllib.error
import urllib.parse
import urllib.request

import pytest
from browser_support import set_box

from app.headless import wait_for_render
from vibring_core import Design, compute_spectra
from websocket_support import closed_by_server, open_websocket, text_frame

pytestmark = pytest.mark.browser

#: Every text on the page, shadow roots included (Panel renders into them).
ALL_TEXT = """() => {
  const out = [];
  const walk = (root) => {
    for (const el of root.querySelectorAll('*')) {
      if (el.shadowRoot) walk(el.shadowRoot);
    }
    out.push(root.textContent || '');
    for (const el of root.querySelectorAll('input')) out.push(el.value || '');
  };
  walk(document);
  return out.join('\\n');
}"""

#: Elements a payload would have injected, anywhere (shadow roots included).
INJECTED = """() => {
  let found = [];
  const walk = (root) => {
    for (const el of root.querySelectorAll('*')) {
      if (el.shadowRoot) walk(el.shadowRoot);
      const tag = el.tagName.toLowerCase();
      if (tag === 'script' && (el.textContent || '').includes('__pwned')) found.push('script');
      if (tag === 'img' && el.getAttribute('src') === 'x') found.push('img');
      if (tag === 'svg' && el.hasAttribute('onload')) found.push('svg');
      for (const a of el.getAttributeNames()) {
        if (a.startsWith('on') && (el.getAttribute(a) || '').includes('__pwned')) found.push(a);
      }
    }
  };
  walk(document);
  return found;
}"""

PAYLOADS = [
    "<img src=x onerror=window.__pwned=1>",
    "<script>window.__pwned=1</script>",
    '"><svg onload=window.__pwned=1>',
    "' onmouseover='window.__pwned=1' x='",
    "</div><img src=x onerror=alert(1)>",
]


def _open(page, url, query: dict | str):
    text = query if isinstance(query, str) else urllib.parse.urlencode(query)
    page.goto(f"{url}/?{text}")
    wait_for_render(page)


def test_a_crafted_link_runs_no_script_and_shows_the_text_literally(page, explorer_url):
    """One link carrying a script, img and attribute payload in each of several keys (slider
    inputs, an optional number box, the integer box): none runs, each shows as text."""
    keys = ["kappa", "beta", "link_angle", "f_nb", "capacitance", "points", "f_max"]
    query = dict(zip(keys, PAYLOADS + PAYLOADS))
    dialogs = []
    page.on("dialog", lambda d: (dialogs.append(d.message), d.dismiss()))
    _open(page, explorer_url, {**query, "alpha": "0.3"})
    page.wait_for_timeout(300)
    assert page.evaluate("() => window.__pwned === undefined"), "a payload ran"
    assert dialogs == []
    assert page.evaluate(INJECTED) == []
    text = page.evaluate(ALL_TEXT)
    for key, payload in query.items():
        assert f"Link value {key}: must be" in text, key
        assert payload[:20] in text, f"{key}: shown as text, not markup"
    expected = compute_spectra(Design(alpha=0.3)).summary.peak_ft_db
    assert page.locator("#peak-ft").inner_text() == f"Peak FT: {expected:.2f} dB"


def test_non_finite_and_huge_link_values_never_show_nan_or_infinity(chromium, explorer_url):
    """nan, inf, 1e308 and a long value: messages beside the controls, the default design,
    and no 'NaN' or 'Infinity' on screen at any moment of loading (sampled every 20 ms)."""
    context = chromium.new_context(viewport={"width": 1280, "height": 800})
    context.add_init_script(
        "window.__samples = 0; window.__bad = []; setInterval(() => { try { const t = ("
        + ALL_TEXT + ")(); window.__samples++; const m = t.match(/NaN|Infinity/); "
        "if (m && window.__bad.length < 5) window.__bad.push(t.slice(Math.max(0, m.index - 80),"
        " m.index + 20)) } catch (e) {} }, 20)")
    page = context.new_page()
    _open(page, explorer_url, "kappa=nan&alpha=inf&beta=1e308&f_nb=-inf&k_b=1e308&"
                              "capacitance=NaN&points=1e308&f_in=" + "9" * 400)
    page.wait_for_timeout(300)
    assert page.evaluate("() => window.__samples") > 10
    assert page.evaluate("() => window.__bad") == []
    text = page.evaluate(ALL_TEXT)
    assert "NaN" not in text and "Infinity" not in text
    final = page.evaluate(ALL_TEXT)
    for message in ("kappa must be in [0.001, 0.999]; got nan",
                    "alpha must be in [0, 0.99]; got inf",
                    "beta must be in [0.01, 0.999]; got 1e+308",
                    "Link value points: must be an integer; got '1e308'"):
        assert message in final, message
    expected = compute_spectra(Design()).summary.peak_ft_db
    assert page.locator("#peak-ft").inner_text() == f"Peak FT: {expected:.2f} dB"
    context.close()


@pytest.mark.parametrize("query,status", [
    ("kappa=" + "1" * 8000, 414),             # Panel's digit parsing once answered 500
    ("kappa=" + "1" * 60_000, 414),
    ("x=" + "a" * 100_000, 414),
    ("kappa=0.5&" * 5000, 400),               # Tornado refuses more than 1000 arguments
])
def test_an_over_long_link_gets_a_clean_4xx(explorer_url, query, status):
    with pytest.raises(urllib.error.HTTPError) as info:
        urllib.request.urlopen(f"{explorer_url}/?{query}", timeout=30)
    assert info.value.code == status
    with info.value:  # its socket closed here, not left to the collector
        body = info.value.read().decode()
    if status == 414:
        assert "This link is too long" in body and 'href="/"' in body
    # The server is still fine.
    with urllib.request.urlopen(f"{explorer_url}/liveness", timeout=10) as r:
        assert r.status == 200


_set_model = set_box


WEBSOCKET_VALUES = [
    ("k_b", -50.0, "k_b must be in [1e-06, 1e+07] N/µm; got -50 N/µm"),
    ("k_b", 2e7, "k_b must be in [1e-06, 1e+07] N/µm; got 2e+07 N/µm"),
    ("kappa", 1e-300, "kappa must be in [0.001, 0.999]; got 1e-300"),
    ("points", 1_000_000_000, "points must be in [2, 100000]; got 1e+09"),
    ("points", "2.5", "points must be an integer in [2, 100000]; got '2.5'"),
    ("capacitance", "abc", "capacitance must be a number in [1e-06, 1e+06] µF; got 'abc'"),
    ("f_min", 20_000.0, "f_min must be less than f_max"),
]


def test_values_sent_through_the_websocket_are_validated_on_the_server(page, explorer_url):
    """Each value is refused with the message the page gives, the design stays, and the
    session goes on (one page, the values in turn)."""
    from app.ui.controls import label
    from vibring_core.design import GRID

    _open(page, explorer_url, {})
    page.get_by_text(GRID, exact=True).click()  # its card starts collapsed: points, f_min
    page.get_by_label(label(Design.param["points"]), exact=True).wait_for(timeout=10_000)
    before = page.locator("#peak-ft").inner_text()
    alpha = 0.2
    for name, value, message in WEBSOCKET_VALUES:
        assert _set_model(page, name, value)
        page.get_by_text(message).wait_for(timeout=10_000)
        assert page.locator("#peak-ft").inner_text() == before, name
        # The session is not poisoned: a good move still works, and the message goes.
        handle = page.get_by_role("slider").nth(1)  # α
        handle.focus()
        page.keyboard.press("ArrowRight")
        alpha = round(alpha + 0.01, 2)
        expected = compute_spectra(Design(alpha=alpha)).summary.peak_ft_db
        page.locator("#peak-ft", has_text=f"Peak FT: {expected:.2f} dB").wait_for(
            timeout=10_000)
        assert page.get_by_text(message).count() == 0, "the old message cleared"
        before = page.locator("#peak-ft").inner_text()
    assert "Traceback" not in page.evaluate(ALL_TEXT)


def test_a_foreign_websocket_origin_is_refused(explorer_url):
    """A session's websocket, with its valid token: opened from the explorer's own origin it
    connects; from a foreign origin it is refused (403)."""
    status, sock = open_websocket(explorer_url)
    with sock:
        assert status.startswith(b"HTTP/1.1 101"), status
    status, sock = open_websocket(explorer_url, origin="http://evil.example")
    with sock:
        assert status.startswith(b"HTTP/1.1 403"), status


def test_an_over_large_websocket_message_is_refused(explorer_url, caplog):
    """Bokeh accepts 20 MB by default; the explorer's server closes a connection that sends
    more than 1 MB (its own messages are a few kB)."""
    from app.serve.server import WEBSOCKET_MAX_MESSAGE_BYTES

    def send(size):
        """Whether the server closed the socket after a frame of ``size`` bytes of junk."""
        status, sock = open_websocket(explorer_url)
        with sock:
            assert status.startswith(b"HTTP/1.1 101"), status
            try:
                sock.sendall(text_frame(b"x" * size))
            except (ConnectionResetError, BrokenPipeError):
                return True  # dropped while the frame was still going out
            return closed_by_server(sock, 3.0)[0]

    def parse_errors():
        return sum("failed to parse a message" in r.getMessage() for r in caplog.records)

    # Junk under the limit reaches Bokeh: it waits for more, or says it cannot parse it.
    before = parse_errors()
    assert send(1000) is False or parse_errors() > before
    # Over the limit Tornado drops the connection before Bokeh reads a byte of it.
    before = parse_errors()
    assert send(WEBSOCKET_MAX_MESSAGE_BYTES + 1000) is True
    assert parse_errors() == before
    with urllib.request.urlopen(f"{explorer_url}/liveness", timeout=10) as r:
        assert r.status == 200
