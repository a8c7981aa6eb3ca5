"""What each ``vibring`` command does with its parsed options (``cmd_<command>(args)`` →
exit status); Panel, Bokeh and Playwright are imported only by the commands that need them."""

from __future__ import annotations

import sys

from app.cli.options import design_from_args, read_ring_json, spectra_from_args
from app.cli.output import (EXIT_CHECK_FAILED, MissingDependency, to_json, write_atomically,
                            write_netcdf, write_output)


def cmd_spectra(args) -> int:
    from vibring_core.export import spectra_csv, spectra_json

    spectra = spectra_from_args(args)
    text = spectra_csv(spectra) if args.format == "csv" else spectra_json(spectra) + "\n"
    write_output(text, args.output)
    return 0


def cmd_check(args) -> int:
    from vibring_core.checks import design_checks
    from vibring_core.export import checks_json, checks_text

    if getattr(args, "ring", None) is None:
        checks = design_checks(design_from_args(args, args.design_class))
    else:
        from vibring_core.checks import spectra_checks

        checks = spectra_checks(spectra_from_args(args))
    write_output(checks_text(checks, args.units) if args.format == "text"
                 else checks_json(checks) + "\n", args.output)
    return EXIT_CHECK_FAILED if any(c.status == "fail" for c in checks) else 0


def cmd_report(args) -> int:
    from vibring_core.checks import design_checks
    from vibring_core.study import compute_spectra

    from app.ui.report import report_html

    if getattr(args, "ring", None) is not None:  # a ring given by its parts
        from vibring_core.checks import spectra_checks

        spectra = spectra_from_args(args)
        write_output(report_html(args.design_class(), spectra, spectra_checks(spectra),
                                 given_ring=True, units=args.units), args.output)
        return 0
    design = design_from_args(args, args.design_class)
    spectra = compute_spectra(design)
    write_output(report_html(design, spectra, design_checks(design, spectra),
                             units=args.units), args.output)
    return 0


def cmd_sweep(args) -> int:
    import numpy as np

    from vibring_core.design_space import sweep

    cls = args.design_class
    names = cls.input_parameters()
    axes = {n: getattr(args, n) for n in names if isinstance(getattr(args, n, None), np.ndarray)}
    fixed = {n: getattr(args, n) for n in names
             if getattr(args, n, None) is not None and n not in axes}
    if not axes:
        raise ValueError("sweep needs at least one axis, e.g. --kappa 0.3:0.95:66")
    design = cls(**fixed)
    design.validate()
    total = int(np.prod([a.size for a in axes.values()]))
    show = sys.stderr.isatty() and total > 20_000

    def progress(done, of):
        if show:
            print(f"\rvibring sweep: {done / of:4.0%} ({done}/{of} designs)", end="",
                  file=sys.stderr, flush=True)

    try:
        result = sweep(design, progress=progress, scheduler=args.scheduler, **axes)
    except ImportError as exc:
        raise MissingDependency(str(exc)) from None
    if show:
        print(file=sys.stderr)
    output = args.output
    if output is not None and output.endswith(".nc"):
        try:
            dataset = result.to_xarray()
        except ImportError as exc:
            raise MissingDependency(str(exc)) from None
        write_atomically(output, lambda path: write_netcdf(dataset, path))
        return 0
    write_output(result.to_csv, output)
    return 0


def cmd_tolerance(args) -> int:
    from vibring_core.tolerancing import tolerance

    design = design_from_args(args, args.design_class)
    spreads = dict(args.spread or [])
    if not spreads:
        raise ValueError("tolerance needs at least one --spread, e.g. --spread "
                         "capacitance=normal:0.05")
    show = sys.stderr.isatty() and args.n >= 10_000

    def progress(done, of):
        if show:
            print(f"\rvibring tolerance: {done / of:4.0%} ({done}/{of} builds)", end="",
                  file=sys.stderr, flush=True)

    r = tolerance(design, spreads, n=args.n, seed=args.seed,
                  target_peak_ft_db=args.target_peak_ft_db, progress=progress,
                  retune=args.retune)
    if show:
        print(file=sys.stderr)
    out = {
        "inputs": design.inputs(), "spreads": {k: list(v) for k, v in spreads.items()},
        "n": r.n, "seed": r.seed, "target_peak_ft_db": args.target_peak_ft_db,
        "circuit": "re-tuned per unit (its rule)" if args.retune else "fixed as built",
        "yield_checks": r.yield_checks, "yield_sound": r.yield_sound,
        "yield_target": r.yield_target,
        "percentiles": {k: dict(zip(("p5", "p50", "p95"), v)) for k, v in
                        r.percentiles.items()},
    }
    if args.bands:  # the frequency-resolved bands: ~340 kB at 2001 points, so only if asked
        out.update({"frequency_hz": r.frequency_hz,
                    "ft_db_bands": dict(zip(("p5", "p50", "p95"), r.ft_db_bands)),
                    "power_mean_w_bands": dict(zip(("p5", "p50", "p95"),
                                                   r.power_mean_bands))})
    write_output(to_json(out), args.output)
    return 0


def cmd_optimise(args) -> int:
    from vibring_core.optimisation import optimise

    design = design_from_args(args, args.design_class)
    free = tuple(n.strip() for n in args.free.split(",") if n.strip())
    if args.spread and not args.robust:
        raise ValueError("--spread: give --robust yield or --robust p95 too (a robust "
                         "optimum under these tolerances)")
    if args.robust:
        from vibring_core.optima import side_by_side

        if not args.spread:
            raise ValueError("--robust needs the tolerances: --spread NAME=KIND:WIDTH (repeat)")
        if args.target or args.unconstrained:
            raise ValueError("--robust: the builds' checks are the constraint; leave out "
                             "--target and --unconstrained")
        result = side_by_side(design, dict(args.spread), free=free, objective=args.objective,
                              robust=args.robust, builds=args.builds,
                              bounds=dict(args.bound or []) or None, seed=args.seed)
        write_output(to_json({"inputs": design.inputs(), "free": list(free), **result}),
                     args.output)
        return 0
    r = optimise(design, free=free, objective=args.objective,
                 constraints=None if args.unconstrained else "checks",
                 bounds=dict(args.bound or []) or None, seed=args.seed,
                 targets=dict(args.target or []) or None)
    write_output(to_json({
        "inputs": design.inputs(), "free": list(free), "objective": r.objective,
        "value": r.value, "feasible": r.feasible, "evaluations": r.evaluations,
        "at_bounds": r.at_bounds, "binding": list(r.binding),
        "bounds": {k: list(v) for k, v in r.record["bounds"].items()},
        "targets": {k: list(v) for k, v in (r.record["targets"] or {}).items()},
        "seed": r.record["seed"], "design": r.design.inputs(),
    }), args.output)
    return 0 if r.feasible else EXIT_CHECK_FAILED


def cmd_front(args) -> int:
    from vibring_core.front import front

    design = design_from_args(args, args.design_class)
    free = tuple(n.strip() for n in args.free.split(",") if n.strip())
    objectives = tuple(n.strip() for n in args.objectives.split(",") if n.strip())
    result = front(design, free=free, objectives=objectives, n=args.n,
                   bounds=dict(args.bound or []) or None, seed=args.seed)
    write_output(result.to_csv, args.output)
    return 0


def cmd_sobol(args) -> int:
    from vibring_core.global_sensitivity import sobol_indices

    design = design_from_args(args, args.design_class)
    if not args.spread:
        raise ValueError("--spread: give at least one tolerance, e.g. capacitance=normal:0.05")
    try:
        result = sobol_indices(design, dict(args.spread), n=args.n, seed=args.seed)
    except ImportError as exc:
        raise MissingDependency(str(exc)) from None
    write_output(to_json({"inputs": design.inputs(), **result.to_dict()}), args.output)
    return 0


def cmd_identify(args) -> int:
    from app.cli.loadframe import fit_from_args

    write_output(to_json(fit_from_args(args, read_ring_json).to_dict()), args.output)
    return 0


def cmd_test_report(args) -> int:
    from app.cli.loadframe import fit_from_args, loop_choice
    from app.ui.test_report import test_report_html

    loop = loop_choice(args.loop)
    design = design_from_args(args, args.design_class)
    fit = fit_from_args(args, read_ring_json)
    write_output(test_report_html(fit, design, loop), args.output)
    return 0


def cmd_snapshot(args) -> int:
    # Bad input is reported before any browser is needed.
    design = design_from_args(args, args.design_class)
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        raise MissingDependency(
            "vibring snapshot needs Playwright and Chromium: pip install 'vibring[test]' "
            "(or pip install playwright) and apt-get install chromium") from None
    from app.snapshot import snapshot

    for path in snapshot(design, args.output, width=args.width, height=args.height):
        print(path)
    return 0
