"""Sessions come and go: 40 Chromium tabs opened and closed one after another, then tabs
killed without closing their websocket (their browser SIGKILLed), against one ``vibring serve``
(defaults); how fast each session is freed, and the server's memory before, after and 45 s
after the last one left. Run on the allocator the server picks itself (jemalloc where
installed) and on Python's own (``PYTHONMALLOC=pymalloc``), side by side in the one run.

    python benchmarks/soak.py [--sessions 40] [--killed 10] [--after 45] [--output ...soak.json]

Each tab is a real headless Chromium page (drawn, one κ key answered), closed or killed only
after its page is drawn; the next opens once the server has logged the last one closed.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from room import rss_mb  # noqa: E402

#: "default": what `vibring serve` picks itself (jemalloc where installed, else glibc's
#: malloc: app/cli/serving.py); "pymalloc": Python's own, set by ``PYTHONMALLOC``.
ALLOCATORS = ("default", "pymalloc")


def closed_count(log: Path) -> int:
    return log.read_text().count("session closed")


def wait_closed(log: Path, count: int, timeout: float = 60.0) -> float:
    """Seconds until the server has logged ``count`` sessions closed (``inf`` if it never
    does within ``timeout``)."""
    start = time.monotonic()
    while closed_count(log) < count:
        if time.monotonic() - start > timeout:
            return float("inf")
        time.sleep(0.02)
    return time.monotonic() - start


def one_tab(browser, url: str) -> None:
    """Open the explorer, wait until it is drawn, answer one κ key."""
    from app.ui.controls import label
    from app.headless import wait_for_render
    from vibring_core import Design

    page = browser.new_page()
    page.set_viewport_size({"width": 1400, "height": 900})
    page.goto(url)
    wait_for_render(page, whole_page=False)
    old = page.inner_text("#peak-ft")
    page.get_by_role("slider", name=label(Design.param["kappa"]), exact=True).focus()
    page.keyboard.press("ArrowRight")
    deadline = time.monotonic() + 30
    while page.inner_text("#peak-ft") == old:
        if time.monotonic() > deadline:
            raise TimeoutError("the κ key was not answered within 30 s")
        page.wait_for_timeout(20)
    return page


@contextlib.contextmanager
def own_chromium():
    """Chromium started here (not by Playwright), so that it can be SIGKILLed like a crashed
    or killed browser: ``(cdp_url, process)``."""
    from app.headless import CHROMIUM_ARGS, chromium_path, free_port

    port = free_port()
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.Popen([chromium_path(), "--headless=new", *CHROMIUM_ARGS,
                                 f"--remote-debugging-port={port}", f"--user-data-dir={profile}",
                                 "about:blank"], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, start_new_session=True)
        try:
            yield f"http://127.0.0.1:{port}", proc
        finally:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def connect_cdp(pw, cdp_url: str, timeout: float = 20.0):
    deadline = time.monotonic() + timeout
    while True:
        try:
            return pw.chromium.connect_over_cdp(cdp_url)
        except Exception:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


def measure(args, allocator: str) -> dict:
    from playwright.sync_api import sync_playwright

    from app.headless import free_port, launch, wait_until_live

    port = free_port()
    url = f"http://127.0.0.1:{port}/"
    result: dict = {"allocator": allocator, "sessions": args.sessions, "killed": args.killed}
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        log = Path(tmp) / "server.log"
        env = {k: v for k, v in os.environ.items()
               if k not in ("PYTHONMALLOC", "LD_PRELOAD", "MALLOC_CONF")}
        if allocator != "default":
            env["PYTHONMALLOC"] = allocator
        with log.open("w") as out:
            server = subprocess.Popen([sys.executable, "-m", "app", "serve", "--port", str(port),
                                       "--max-builds-per-client", "1000"], cwd=ROOT, env=env,
                                      stdout=out, stderr=subprocess.STDOUT)
        try:
            wait_until_live(url + "liveness")
            maps = Path(f"/proc/{server.pid}/maps").read_text()
            result["jemalloc"] = "libjemalloc" in maps
            result["rss_fresh_mb"] = rss_mb(server.pid)
            browser = launch(pw)
            closed = 0
            page = one_tab(browser, url)  # the first page: imports, caches, the allocator's
            page.close()                  # first arenas (the baseline is after it)
            closed += 1
            wait_closed(log, closed)
            time.sleep(5.0)  # its deferred collection
            result["rss_before_mb"] = rss_mb(server.pid)

            freed = []
            for _ in range(args.sessions):
                page = one_tab(browser, url)
                page.close()
                closed += 1
                freed.append(wait_closed(log, closed))
            result["rss_after_closed_mb"] = rss_mb(server.pid)
            browser.close()

            killed = []
            for _ in range(args.killed):
                with own_chromium() as (cdp_url, proc):
                    own = connect_cdp(pw, cdp_url)
                    one_tab(own.contexts[0], url)
                    os.killpg(proc.pid, signal.SIGKILL)  # no websocket close: the tab is gone
                    closed += 1
                    killed.append(wait_closed(log, closed))
            result["rss_after_killed_mb"] = rss_mb(server.pid)
            time.sleep(args.after)
            result["rss_after_mb"] = rss_mb(server.pid)
            result["after_s"] = args.after
            result["freed_after_close_s"] = _stats(freed)
            result["freed_after_kill_s"] = _stats(killed)
            text = log.read_text()
            result["sessions_logged_opened"] = text.count("session opened")
            result["sessions_logged_closed"] = text.count("session closed")
            last = [line for line in text.splitlines() if "session closed" in line][-1]
            result["open_at_end"] = int(last.rsplit("(", 1)[1].split()[0])
        finally:
            server.terminate()
            server.wait(timeout=20)
    base = result["rss_before_mb"]
    result["target_mb"] = 1.2 * base + 30
    result["met"] = result["rss_after_mb"] <= result["target_mb"]
    return result


def _stats(values: list[float]) -> dict:
    v = sorted(values)
    return {"n": len(v), "median": statistics.median(v), "max": v[-1]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=40)
    parser.add_argument("--killed", type=int, default=10)
    parser.add_argument("--after", type=float, default=45.0)
    parser.add_argument("--allocators", default=",".join(ALLOCATORS))
    parser.add_argument("--output", default=str(ROOT / "benchmarks" / "soak.json"))
    args = parser.parse_args(argv)
    results = {a: measure(args, a) for a in args.allocators.split(",")}
    Path(args.output).write_text(json.dumps(results, indent=2) + "\n")
    for name, r in results.items():
        print(f"\n{name} allocator{' (jemalloc)' if r['jemalloc'] else ''}: {r['sessions']} tabs "
              f"closed, {r['killed']} killed")
        print(f"  session freed after close: median {r['freed_after_close_s']['median']:.2f} s,"
              f" max {r['freed_after_close_s']['max']:.2f} s; after a kill: median "
              f"{r['freed_after_kill_s']['median']:.2f} s, max "
              f"{r['freed_after_kill_s']['max']:.2f} s; {r['open_at_end']} open at the end")
        print(f"  RSS fresh {r['rss_fresh_mb']:.0f} MB, after the first page "
              f"{r['rss_before_mb']:.0f} MB → after {r['sessions']} closed "
              f"{r['rss_after_closed_mb']:.0f} MB → after the killed "
              f"{r['rss_after_killed_mb']:.0f} MB → {r['after_s']:.0f} s later "
              f"{r['rss_after_mb']:.0f} MB (target ≤ {r['target_mb']:.0f} MB: "
              f"{'met' if r['met'] else 'not met'})")
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
