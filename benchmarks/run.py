"""vibring benchmarks: core speed, the server-side update, and end-to-end latency in Chromium.

    python benchmarks/run.py [--presses 60] [--output benchmarks/results.json]

Every comparison is measured side by side in the same run (absolute times drift on a shared
machine). Latencies are reported as p50 and p95.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import os
import platform
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vibring_core import Design, compute_spectra, design_checks  # noqa: E402
from vibring_core.study import baseline_on_grid, frequency_grid  # noqa: E402


def timeit(fn, repeat: int, warmup: int = 3) -> list[float]:
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def stats(samples_s: list[float]) -> dict:
    ms = sorted(x * 1e3 for x in samples_s)
    return {"p50_ms": statistics.median(ms), "p95_ms": ms[min(len(ms) - 1,
                                                               int(0.95 * len(ms)))],
            "n": len(ms)}


# -- 1. core ---------------------------------------------------------------------------------
def scalar_loop(design: Design, frequencies) -> dict:
    """The straightforward script: Table 10 one frequency at a time with cmath, producing the
    same spectra as :class:`~vibring_core.Spectra` (lists instead of arrays)."""
    k, a, b = design.kappa, design.alpha, design.beta
    phi = math.radians(design.link_angle)
    m = design.k_b / (2 * math.pi * design.f_nb) ** 2
    f_n = b * design.f_nb
    k_vr_n = design.k_b * b * b / (1 - b * b)
    rc = 1 / (2 * math.pi * f_n * math.sqrt(1 - k * k))
    g = 1 + math.cos(2 * phi) / math.sin(phi) ** 2
    h_n = 1 + k * k / (1 - k * k + 1 / (2j * math.pi * f_n * rc))
    k_sc = (1 - a) * k_vr_n / g / h_n.real
    k_cage = a * k_vr_n
    kb = design.k_b * (1 + 1j * design.eta_b)
    out = {name: [] for name in ("force_transmissibility", "baseline_force_transmissibility",
                                 "dynamic_compliance", "baseline_dynamic_compliance",
                                 "stack_stiffness", "ring_stiffness", "stack_force",
                                 "stack_loss_factor", "ring_loss_factor", "power_mean",
                                 "power_peak")}
    for f in frequencies:
        w = 2 * math.pi * f
        h = 1 + k * k / (1 - k * k + 1 / (1j * w * rc))
        ks = k_sc * h
        kvr = k_cage + ks * g
        keff = kb * kvr / (kb + kvr)
        c = 1 / (-w * w * m + keff)
        cb = 1 / (-w * w * m + kb)
        ft = c * keff
        fs = design.f_in * ft * math.tan(phi) * (1 - k_cage / kvr)
        p = k * k * abs(fs) ** 2 / (k_sc * abs(1 + 1 / (1j * w * rc)) ** 2 * rc)
        for name, value in (("force_transmissibility", ft),
                            ("baseline_force_transmissibility", cb * kb),
                            ("dynamic_compliance", c), ("baseline_dynamic_compliance", cb),
                            ("stack_stiffness", ks), ("ring_stiffness", kvr),
                            ("stack_force", fs), ("stack_loss_factor", ks.imag / ks.real),
                            ("ring_loss_factor", kvr.imag / kvr.real), ("power_mean", p / 2),
                            ("power_peak", p)):
            out[name].append(value)
    return out


def bench_core(repeat: int) -> dict:
    design = Design()
    f = frequency_grid(design.f_min, design.f_max, design.points)
    spectra = compute_spectra(design)
    reference = scalar_loop(design, f)
    for name, values in reference.items():  # the two ways compute the same thing
        np.testing.assert_allclose(getattr(spectra, name), values, rtol=1e-9)
    # A κ move, as on the explorer's slider: everything that depends on the ring is computed
    # again; the baseline (driveline only) is reused, as compute_spectra does.
    moves = [Design(kappa=0.70), Design(kappa=0.71)]
    i = [0]

    def alternate(designs, cold=False):
        def run():
            i[0] ^= 1
            if cold:  # nothing reused: the baseline is computed again too
                baseline_on_grid.cache_clear()
            return compute_spectra(designs[i[0]])
        return run

    # Interleaved: the three are timed in turn within each round, so that the shared machine's
    # drifting load falls on all of them alike and the ratios compare like with like.
    hot_run, cold_run = alternate(moves), alternate(moves, cold=True)
    vec, cold, loop = [], [], []
    every = max(1, repeat // max(20, repeat // 20))
    for _ in range(3):
        hot_run(), cold_run(), scalar_loop(design, f)  # warm-up
    for k in range(repeat):
        for run, out in ((hot_run, vec), (cold_run, cold)):
            t = time.perf_counter()
            run()
            out.append(time.perf_counter() - t)
        if k % every == 0:
            t = time.perf_counter()
            scalar_loop(design, f)
            loop.append(time.perf_counter() - t)
    checks = timeit(lambda: design_checks(design, spectra), repeat)
    return {"compute_spectra_2001": stats(vec), "compute_spectra_2001_cold": stats(cold),
            "scalar_loop_2001": stats(loop), "design_checks": stats(checks),
            "speedup_vs_scalar_loop": statistics.median(loop) / statistics.median(vec),
            "speedup_cold_vs_scalar_loop": statistics.median(loop) / statistics.median(cold)}


def bench_server_update(repeat: int) -> dict:
    """One κ change arriving as the browser sends it (the slider's Bokeh model changes) → Panel
    processes it → every data source, range, pane and widget model of the page is assigned.

    The whole page is built into a document, as for a session, so every Panel pane and widget
    has its Bokeh model and really updates it. Not included: decoding the browser's message,
    encoding the patch and writing it to the socket (measured live, in the browser run).
    """
    from bokeh.document import Document
    from panel.io.state import set_curdoc

    from app.ui.page import create_app

    doc = Document()
    with set_curdoc(doc):
        template = create_app()
        template.server_doc(doc)
    slider = template.explorer.controls.widgets["kappa"]
    model = next(m for m in doc.models  # the slider's data model, as the browser changes it
                 if getattr(m, "label", None) == slider.label and "step" in m.properties())
    values = [0.71, 0.72]
    i = [0]

    def move():
        i[0] ^= 1
        with set_curdoc(doc):
            model.value = values[i[0]]

    out = stats(timeit(move, repeat))
    if template.explorer.state.design.kappa not in values:  # the change must have landed
        raise RuntimeError("the κ change did not reach the explorer")
    return out


# -- notebook way: recompute, then redraw five plots with matplotlib ---------------------------
def bench_matplotlib(repeat: int) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 2, figsize=(12, 9), dpi=100)
    values = [0.70, 0.71]
    i = [0]

    def redraw():
        i[0] ^= 1
        s = compute_spectra(Design(kappa=values[i[0]]))
        f = s.frequency_hz
        panels = [(20 * np.log10(np.abs(s.force_transmissibility)), "FT [dB]", "linear"),
                  (np.abs(s.dynamic_compliance) * 1e6, "|c| [µm/N]", "log"),
                  (s.ring_loss_factor, "η", "linear"),
                  (s.power_mean * 1e3, "P_mean [mW]", "log"),
                  (s.ring_stiffness.real / 1e6, "Re k [N/µm]", "linear")]
        for ax, (y, label, yscale) in zip(axes.flat, panels):
            ax.clear()
            ax.plot(f, y)
            ax.set_xscale("log")
            ax.set_yscale(yscale)
            ax.set_ylabel(label)
            ax.axvline(s.derived.f_n_target_hz, ls="--")
        buf = io.BytesIO()
        fig.savefig(buf, format="png")

    return stats(timeit(redraw, max(20, repeat // 10), warmup=2))


# -- 2./3. browser -------------------------------------------------------------------------------
E2E_JS = """
([sourceName, textName]) => { window.__done = new Promise(resolve => {
  const doc = Bokeh.documents[0];
  const source = doc.get_model_by_name(sourceName);
  const text = doc.get_model_by_name(textName) ||
    [...doc.all_models].find(m => typeof m.text === "string" && m.text.includes("peak-ft"));
  let t0 = null, dataAt = null, textAt = null, done = false;
  const finish = () => {
    if (done || dataAt === null || textAt === null) return;
    done = true;
    requestAnimationFrame(() => requestAnimationFrame(() => resolve(performance.now() - t0)));
  };
  window.addEventListener("keydown", () => { t0 = performance.now(); }, {capture: true, once: true});
  source.properties.data.change.connect(() => { if (t0 !== null && dataAt === null) { dataAt = performance.now(); finish(); } });
  text.properties.text.change.connect(() => { if (t0 !== null && textAt === null) { textAt = performance.now(); finish(); } });
}); }
"""


def kappa_latencies(page, presses: int, warmup: int = 5, gap_ms: float = 40) -> list[float]:
    """κ arrow key → headline and plots repainted [ms] (:data:`E2E_JS`), ``presses`` of them
    after ``warmup`` dropped, right and left in turn, ``gap_ms`` apart."""
    page.get_by_role("slider").first.focus()
    out = []
    for i in range(presses + warmup):
        page.evaluate(E2E_JS, ["source_ft", "headline"])
        page.keyboard.press("ArrowRight" if i % 2 == 0 else "ArrowLeft")
        value = page.evaluate("() => window.__done")
        page.wait_for_timeout(gap_ms)
        if i >= warmup:
            out.append(value)
    return out


#: Like :data:`E2E_JS`, and also until the design map's image has changed (when there is one).
MAP_JS = """
([withMap]) => { window.__done = new Promise(resolve => {
  const doc = Bokeh.documents[0];
  const source = doc.get_model_by_name("source_ft");
  const text = doc.get_model_by_name("headline") ||
    [...doc.all_models].find(m => typeof m.text === "string" && m.text.includes("peak-ft"));
  const map = doc.get_model_by_name("source_map");
  let t0 = null, dataAt = null, textAt = null, mapAt = withMap ? null : 0, done = false;
  const out = {};
  const finish = () => {
    if (done || dataAt === null || textAt === null) return;
    if (out.plots === undefined) {
      out.plots = -1;
      requestAnimationFrame(() => requestAnimationFrame(() => {
        out.plots = performance.now() - t0; if (mapAt !== null) resolve(out); }));
    }
    if (mapAt === null) return;
    done = true;
    requestAnimationFrame(() => requestAnimationFrame(() => {
      out.all = performance.now() - t0; if (out.plots >= 0) resolve(out);
      else setTimeout(() => resolve(out), 50); }));
  };
  window.addEventListener("keydown", () => { t0 = performance.now(); }, {capture: true, once: true});
  source.properties.data.change.connect(() => { if (t0 !== null && dataAt === null) { dataAt = performance.now(); finish(); } });
  text.properties.text.change.connect(() => { if (t0 !== null && textAt === null) { textAt = performance.now(); finish(); } });
  if (withMap) map.properties.data.change.connect(() => { if (t0 !== null && mapAt === null) { mapAt = performance.now(); finish(); } });
}); }
"""


#: β key → the full (64×64) map painted: it follows once the design has rested 250 ms.
FINAL_MAP_JS = """
() => { window.__final = new Promise(resolve => {
  const map = Bokeh.documents[0].get_model_by_name("source_map");
  let t0 = null;
  window.addEventListener("keydown", () => { t0 = performance.now(); }, {capture: true, once: true});
  const seen = () => { if (t0 !== null && map.tags.includes("final") && map.data.image[0].shape[0] === 64)
    requestAnimationFrame(() => requestAnimationFrame(() => resolve(performance.now() - t0))); };
  map.properties.data.change.connect(seen);
}); }
"""


def bench_map(presses: int) -> dict:
    """β key → painted, with the design map hidden (``?map=off``) and shown (it is recomputed
    on every β step: β is not one of its axes), in one server, one browser, side by side; and
    β key → the full 64×64 map painted once the design rests."""
    from playwright.sync_api import sync_playwright

    from app.ui.controls import label
    from app.headless import free_port, launch, wait_for_render

    port = free_port()
    server = _start([sys.executable, "-m", "app", "serve", "--port", str(port)], port)
    out = {}
    try:
        with sync_playwright() as pw:
            browser = launch(pw)
            for name, query in (("without_map", "?map=off"), ("with_map", "")):
                ctx = browser.new_context(viewport={"width": 1600, "height": 1000})
                page = ctx.new_page()
                page.goto(f"http://127.0.0.1:{port}/{query}")
                wait_for_render(page, whole_page=False)
                page.wait_for_timeout(500)
                handle = page.get_by_role("slider", name=label(Design.param["beta"]),
                                          exact=True)
                handle.focus()
                plots, everything = [], []
                for n in range(presses + 5):
                    page.evaluate(MAP_JS, [name == "with_map"])
                    page.keyboard.press("ArrowRight" if n % 2 == 0 else "ArrowLeft")
                    value = page.evaluate("() => window.__done")
                    page.wait_for_timeout(60)
                    if n >= 5:
                        plots.append(value["plots"] / 1e3)
                        everything.append(value.get("all", value["plots"]) / 1e3)
                out[name] = {"plots_and_headline": stats(plots), "everything": stats(everything)}
                if name == "with_map":
                    final = []
                    for n in range(10):
                        page.evaluate(FINAL_MAP_JS)
                        page.keyboard.press("ArrowRight" if n % 2 == 0 else "ArrowLeft")
                        final.append(page.evaluate("() => window.__final") / 1e3)
                        page.wait_for_timeout(100)
                    out[name]["full_map_after_rest"] = stats(final)
                ctx.close()
            browser.close()
    finally:
        _stop(server)
    out["ratio_p50_everything"] = (out["with_map"]["everything"]["p50_ms"]
                                   / out["without_map"]["everything"]["p50_ms"])
    return out


def _rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError("no VmRSS")


def _start(argv, port):
    from app.headless import wait_until_live

    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            cwd=ROOT)
    wait_until_live(f"http://127.0.0.1:{port}/liveness", timeout=60)
    return proc


def _stop(proc):
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()


def bench_browser(presses: int, loads: int, sessions: int) -> dict:
    from playwright.sync_api import sync_playwright

    from app.headless import free_port, launch, wait_for_render

    port_app, port_floor = free_port(), free_port()
    trace = Path(tempfile.mkdtemp()) / "frames.json"
    app = _start([sys.executable, str(ROOT / "benchmarks" / "traced_server.py"), str(port_app),
                  str(trace)], port_app)
    floor = _start([sys.executable, str(ROOT / "benchmarks" / "floor_app.py"), str(port_floor)],
                   port_floor)
    out, explorer_windows = {}, []
    try:
        with sync_playwright() as pw:
            browser = launch(pw)
            for name, url, ready in (
                    ("explorer", f"http://127.0.0.1:{port_app}/", wait_for_render),
                    ("floor", f"http://127.0.0.1:{port_floor}/",
                     lambda pg: pg.wait_for_selector("#peak-ft"))):
                ctx = browser.new_context(viewport={"width": 1600, "height": 1000})
                page = ctx.new_page()
                received = []
                page.on("websocket", lambda ws: ws.on(
                    "framereceived", lambda payload: received.append(
                        len(payload) if isinstance(payload, (bytes, str)) else 0)))
                page.goto(url)
                ready(page)
                page.wait_for_timeout(500)
                lat = []
                bytes_per = []
                handle = page.get_by_role("slider").first
                handle.focus()
                windows = []  # each measured press, on the monotonic clock the server shares
                for n in range(presses + 5):
                    page.evaluate(E2E_JS, ["source_ft", "headline"])  # arms window.__done
                    received.clear()
                    start = time.perf_counter()
                    page.keyboard.press("ArrowRight" if n % 2 == 0 else "ArrowLeft")
                    value = page.evaluate("() => window.__done")
                    windows.append((start * 1e3, time.perf_counter() * 1e3))
                    page.wait_for_timeout(40)
                    if n >= 5:  # warm-up presses dropped
                        lat.append(value / 1e3)
                        bytes_per.append(sum(received))
                if name == "explorer":
                    explorer_windows = windows[5:]
                out[name] = {**stats(lat), "bytes_per_update_p50": statistics.median(bytes_per)}
                ctx.close()
            # first-page-load time and memory per session, explorer only
            load_times = []
            for _ in range(loads):
                ctx = browser.new_context(viewport={"width": 1600, "height": 1000})
                page = ctx.new_page()
                t = time.perf_counter()
                page.goto(f"http://127.0.0.1:{port_app}/")
                wait_for_render(page, whole_page=False)
                load_times.append(time.perf_counter() - t)
                ctx.close()
            out["first_load"] = stats(load_times)
            time.sleep(1.0)
            rss0 = _rss_kb(app.pid)
            ctxs = []
            for _ in range(sessions):
                ctx = browser.new_context(viewport={"width": 1600, "height": 1000})
                page = ctx.new_page()
                page.goto(f"http://127.0.0.1:{port_app}/")
                wait_for_render(page, whole_page=False)
                ctxs.append(ctx)
            time.sleep(1.0)
            rss1 = _rss_kb(app.pid)
            out["memory_per_session_mb"] = (rss1 - rss0) / sessions / 1024
            out["server_rss_mb"] = rss1 / 1024
            for ctx in ctxs:
                ctx.close()
            browser.close()
    finally:
        _stop(app)
        _stop(floor)
    if trace.exists():
        out["server_live"] = server_live(json.loads(trace.read_text()), explorer_windows)
    return out


def server_live(frames: list, windows: list) -> dict:
    """Server-side time per κ press in the running server: from the first frame it received
    in the press's window to the last frame of the data patch it sent (the plots' columns are
    the big binary frames). Both sides read the same monotonic clock (CLOCK_MONOTONIC)."""
    spans = []
    for start, end in windows:
        inside = [(t, kind, size) for t, kind, size in frames if start <= t <= end]
        received = [t for t, kind, _ in inside if kind == "recv"]
        data = [t for t, kind, size in inside if kind == "send" and size > 4000]
        if received and data:
            spans.append((data[-1] - received[0]) / 1e3)
    return stats(spans) if spans else {}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presses", type=int, default=60)
    parser.add_argument("--repeat", type=int, default=400)
    parser.add_argument("--loads", type=int, default=5)
    parser.add_argument("--sessions", type=int, default=5)
    parser.add_argument("--output", default=str(ROOT / "benchmarks" / "results.json"))
    parser.add_argument("--no-browser", action="store_true")
    parser.add_argument("--map-only", action="store_true",
                        help="only the design-map comparison (printed, not written)")
    args = parser.parse_args(argv)
    if args.map_only:
        print(json.dumps(bench_map(args.presses), indent=1))
        return 0

    results = {"machine": {"python": platform.python_version(), "cpu_count": os.cpu_count(),
                           "platform": platform.platform(),
                           "numpy": np.__version__}}
    results["core"] = bench_core(args.repeat)
    results["server_update"] = bench_server_update(args.repeat // 4)
    results["matplotlib_redraw"] = bench_matplotlib(args.repeat)
    if not args.no_browser:
        results["browser"] = bench_browser(args.presses, args.loads, args.sessions)
        # The sessions of the memory measurement close as it ends: let their cleanup (their
        # unused lifetime, then one collection) pass before the map's comparison starts.
        time.sleep(25.0)
        results["design_map"] = bench_map(args.presses)

    core, mpl = results["core"], results["matplotlib_redraw"]
    rows = [
        ("compute_spectra, 2001 points, κ move", core["compute_spectra_2001"]),
        ("compute_spectra, 2001 points, cold", core["compute_spectra_2001_cold"]),
        ("scalar Python loop, 2001 points", core["scalar_loop_2001"]),
        ("design_checks (spectra given)", core["design_checks"]),
        ("server-side update, in process", results["server_update"]),
        ("recompute + matplotlib redraw to PNG", mpl),
    ]
    ratios = {"core_speedup_vs_scalar_loop": core["speedup_vs_scalar_loop"],
              "core_cold_speedup_vs_scalar_loop": core["speedup_cold_vs_scalar_loop"]}
    if "browser" in results:
        b = results["browser"]
        rows += [("end to end: explorer", b["explorer"]), ("end to end: framework floor",
                                                          b["floor"]),
                 ("server-side update, live (frame in → patch out)", b["server_live"]),
                 ("first page load: explorer", b["first_load"])]
        ratios["explorer_p50_over_floor_p50"] = b["explorer"]["p50_ms"] / b["floor"]["p50_ms"]
        ratios["explorer_p50_over_matplotlib_p50"] = b["explorer"]["p50_ms"] / mpl["p50_ms"]
        ratios["server_update_share_of_e2e"] = (results["server_update"]["p50_ms"]
                                                / b["explorer"]["p50_ms"])
        ratios["server_live_share_of_e2e"] = b["server_live"]["p50_ms"] / b["explorer"]["p50_ms"]
        m = results["design_map"]
        rows += [("β key → painted, no map", m["without_map"]["everything"]),
                 ("β key → plots painted, map shown", m["with_map"]["plots_and_headline"]),
                 ("β key → map (24×24 preview) painted too", m["with_map"]["everything"]),
                 ("β key → 64×64 map painted (after 250 ms rest)",
                  m["with_map"]["full_map_after_rest"])]
        ratios["map_shown_over_hidden_p50"] = m["ratio_p50_everything"]
    results["ratios"] = ratios
    print(f"{'measurement':<50} {'p50 [ms]':>10} {'p95 [ms]':>10} {'n':>6}")
    for label, st in rows:
        print(f"{label:<50} {st['p50_ms']:>10.3f} {st['p95_ms']:>10.3f} {st['n']:>6}")
    if "browser" in results:
        b = results["browser"]
        print(f"websocket bytes per update (p50): explorer {b['explorer']['bytes_per_update_p50']:.0f}"
              f", floor {b['floor']['bytes_per_update_p50']:.0f}")
        print(f"server memory per session: {b['memory_per_session_mb']:.1f} MB "
              f"(server RSS {b['server_rss_mb']:.0f} MB with {args.sessions} sessions)")
    for k, v in ratios.items():
        print(f"{k}: {v:.3f}")
    Path(args.output).write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
