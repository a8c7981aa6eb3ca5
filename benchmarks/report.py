"""Print the README's performance tables from benchmarks/results.json (written by run.py).

    python benchmarks/report.py [results.json]
"""

import json
import sys
from pathlib import Path


def tables(r: dict) -> str:
    c, b, m, s, q = (r["core"], r["browser"], r["matplotlib_redraw"], r["server_update"],
                     r["ratios"])
    rows = [
        ("`compute_spectra`, 2001 points, a κ move (spectra, derived numbers, exact peaks; "
         "the driveline-only baseline reused)", c["compute_spectra_2001"], 3),
        ("`compute_spectra`, 2001 points, cold (nothing reused)",
         c["compute_spectra_2001_cold"], 3),
        ("plain scalar Python loop, same 2001 frequencies, same spectra",
         c["scalar_loop_2001"], 1),
        ("`design_checks` (spectra given)", c["design_checks"], 3),
        ("server-side update in process: the slider's model changes → Panel → every source, "
         "range and pane assigned", s, 1),
        ("server-side update live, in the benchmark's server: first frame in → last frame "
         "of the data patch out", b["server_live"], 0),
        (f"end to end in Chromium: κ arrow key → `Peak FT` changed and plots repainted "
         f"({b['explorer']['n']} presses)", b["explorer"], 0),
        ("framework floor: bare Panel app, one slider, one 2001-point line, one text",
         b["floor"], 0),
        ("notebook way: recompute, redraw the same five plots with matplotlib to PNG", m, 0),
    ]
    out = ["| measurement | p50 | p95 |", "| --- | ---: | ---: |"]
    for label, st, digits in rows:
        out.append(f"| {label} | {st['p50_ms']:.{digits}f} ms | {st['p95_ms']:.{digits}f} ms |")
    load = b["first_load"]
    out.append(f"| first page load (navigation → all five plots drawn) | "
               f"{load['p50_ms'] / 1000:.1f} s | {load['p95_ms'] / 1000:.1f} s |")
    if "design_map" in r:
        dm = r["design_map"]
        for label, st in (
                ("β arrow key → plots and headline painted, design map hidden (`?map=off`)",
                 dm["without_map"]["everything"]),
                ("β arrow key → plots painted, design map shown", dm["with_map"]
                 ["plots_and_headline"]),
                ("β arrow key → plots and the recomputed map (24×24 while moving) painted",
                 dm["with_map"]["everything"]),
                ("β arrow key → the 64×64 map painted (the design rests 250 ms first)",
                 dm["with_map"]["full_map_after_rest"])):
            out.append(f"| {label} | {st['p50_ms']:.0f} ms | {st['p95_ms']:.0f} ms |")
    out += ["", "| ratio | measured | target |", "| --- | ---: | ---: |"]

    def verdict(ok):
        return "met" if ok else "not met"

    out += [
        f"| scalar loop / `compute_spectra`, κ move | {q['core_speedup_vs_scalar_loop']:.0f}× | "
        f"≥ 100× — {verdict(q['core_speedup_vs_scalar_loop'] >= 100)} |",
        f"| scalar loop / `compute_spectra`, cold | "
        f"{q['core_cold_speedup_vs_scalar_loop']:.0f}× | "
        f"≥ 100× — {verdict(q['core_cold_speedup_vs_scalar_loop'] >= 100)} |",
        f"| explorer p50 / framework floor p50 | {q['explorer_p50_over_floor_p50']:.2f} | "
        f"≤ 1.3 — {verdict(q['explorer_p50_over_floor_p50'] <= 1.3)} |",
        f"| explorer p50 / matplotlib redraw p50 | {q['explorer_p50_over_matplotlib_p50']:.2f} | "
        f"≤ 0.25 — {verdict(q['explorer_p50_over_matplotlib_p50'] <= 0.25)} |",
        f"| explorer p95 | {b['explorer']['p95_ms']:.0f} ms | "
        f"≤ 150 ms — {verdict(b['explorer']['p95_ms'] <= 150)} |",
        f"| server-side update / end-to-end p50 | {q['server_update_share_of_e2e']:.2f} in "
        f"process, {q['server_live_share_of_e2e']:.2f} live | a small fraction |",
    ]
    if "design_map" in r:
        dm = r["design_map"]["with_map"]["everything"]
        out += [
            f"| map shown / hidden, β key → painted, p50 | "
            f"{q['map_shown_over_hidden_p50']:.2f} | ≤ 1.3 — "
            f"{verdict(q['map_shown_over_hidden_p50'] <= 1.3)} |",
            f"| map shown, β key → painted, p95 | {dm['p95_ms']:.0f} ms | ≤ 200 ms — "
            f"{verdict(dm['p95_ms'] <= 200)} |",
        ]
    out += [
        "",
        f"Websocket bytes per κ step: {b['explorer']['bytes_per_update_p50'] / 1000:.0f} kB "
        f"(floor {b['floor']['bytes_per_update_p50'] / 1000:.0f} kB). Server memory: "
        f"{b['memory_per_session_mb']:.1f} MB per extra session ({b['server_rss_mb']:.0f} MB "
        "RSS with 5 sessions open).",
    ]
    return "\n".join(out)


if __name__ == "__main__":
    path = Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).with_name("results.json"))
    print(tables(json.loads(path.read_text())))
