"""The ``vibring`` command line: spectra and checks without a browser; serve and snapshot.

This is the top layer, the one module that knows both the core and the explorer: ``spectra``
and ``check`` need numpy and param only, and the explorer (Panel, Bokeh, Playwright) is
imported only by ``serve`` and ``snapshot``.

Exit codes: 0 success; 1 ``vibring check`` found a failed check; 2 bad input or an output
that cannot be written (one line on stderr naming the parameter or option, its valid range
and the value); 3 an unexpected internal error (one line, no traceback).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile

from vibring_core.validation import format_range
from vibring_core.design import Design, is_choice
from vibring_core.ring import DESIGN_INPUTS_REPLACED as RING_REPLACES
from vibring_core.ring import DRIVELINE_INPUTS

from vibring_core.links import (UnitError, is_integer_parameter, option_flag, parse_number,
                                parse_quantity, quoted)

#: Exit status of ``vibring check`` when any check fails.
EXIT_CHECK_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit code 2, no usage dump
        self.exit(EXIT_BAD_INPUT, f"vibring: error: {message}\n")


class AxisError(ValueError):
    """A malformed sweep axis: its message says what the axis needs (not the input's range)."""


def _argument(read, integer: bool, valid_range: str, name: str):
    """An argparse type from ``read(text, integer)``: its message gets the valid range."""
    def parse(text):
        try:
            return read(text, integer)
        except (AxisError, UnitError) as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        except ValueError as exc:
            where = f" in {valid_range}" if valid_range else ""
            what, got = str(exc).split(";", 1)
            raise argparse.ArgumentTypeError(f"{what}{where};{got}") from None
    parse.__name__ = name
    return parse


def _number(integer: bool = False, valid_range: str = ""):
    return _argument(parse_number, integer, valid_range, "integer" if integer else "number")


def _integer_in(low: int, high: int):
    """An argparse type: an integer in ``[low, high]``, else one line giving the range."""
    def parse(text):
        try:
            value = parse_number(text, True)
        except ValueError:
            value = None
        if value is None or not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be an integer in [{low}, {high}]; got "
                                             f"{quoted(text)}")
        return value
    parse.__name__ = "integer"
    return parse


#: Seeds of numpy's generators: any non-negative integer below 2**63.
SEED_RANGE = (0, 2**63 - 1)


def max_num_procs() -> int:
    """Most ``vibring serve --num-procs``: two per core (each process holds ~150 MB)."""
    return 2 * (os.cpu_count() or 1)


def add_design_options(parser: argparse.ArgumentParser, design_class: type[Design] = Design,
                       axes: bool = False) -> None:
    """One option per design input, grouped as in the explorer, with its doc, range and
    default as help; with ``axes``, a numeric option also takes a sweep axis
    (:func:`axis_values`)."""
    for group_name, names in design_class.groups().items():
        group = parser.add_argument_group(
            f"{group_name.lower()} (SI units, or the unit after the number: 1.6uF, 49N/um)")
        for name in names:
            p = design_class.param[name]
            if is_choice(p):
                group.add_argument(option_flag(name, p), dest=name, default=None,
                                   choices=list(p.objects), help=f"{p.doc} Default: "
                                                                 f"{p.default}.")
                continue
            valid = format_range(*(p.bounds or (None, None)), p.inclusive_bounds)
            unit = p.spec.unit

            def read(text, integer, p=p):  # a number, with a unit of its input or without
                return parse_quantity(text, p, integer)

            if axes:
                def read_axis(text, integer, read=read):
                    return axis_values(text, integer, read)
                kind = _argument(read_axis, is_integer_parameter(p), valid, "axis")
            else:
                kind = _argument(read, is_integer_parameter(p), valid, "number")
            group.add_argument(
                option_flag(name, p), dest=name, default=None, type=kind,
                metavar="START:STOP:N|A,B,..|VALUE" if axes else name.upper(),
                help=f"{p.doc} Valid: {valid}{'' if unit == '-' else ' ' + unit}. "
                     f"Default: {p.default}.")


def axis_values(text: str, integer: bool = False, read=None):
    """A sweep axis: ``START:STOP:N`` (N values, linear, both ends included) or a comma list
    (``0.5,0.7,0.9``); a plain number is a fixed value. ``read(text, integer)`` reads each
    value (default: a plain number; the design options read a unit of their input too)."""
    parse_number_ = read or parse_number
    from vibring_core.design_space import MAX_DESIGNS

    text = text.strip()
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise AxisError(f"must be START:STOP:N or a comma list; got {quoted(text)}")
        start, stop = parse_number_(parts[0], False), parse_number_(parts[1], False)
        try:
            count = parse_number(parts[2], True)
        except ValueError:
            count = None
        if count is None or not 1 <= count <= MAX_DESIGNS:
            raise AxisError(f"N of START:STOP:N must be an integer in [1, {MAX_DESIGNS}] "
                            f"(the most designs one sweep evaluates); got {quoted(parts[2])}")
        import numpy as np

        return np.linspace(start, stop, count)
    if "," in text:
        import numpy as np

        values = text.split(",")
        if len(values) > MAX_DESIGNS:
            raise AxisError(f"a comma list may hold at most {MAX_DESIGNS} values; got "
                            f"{len(values)}")
        return np.array([parse_number_(v, integer) for v in values], dtype=float)
    return parse_number_(text, integer)


def _axis_or_number(integer: bool, valid_range: str):
    return _argument(axis_values, integer, valid_range, "axis")


def design_from_args(args: argparse.Namespace, design_class: type[Design] = Design) -> Design:
    """A validated design from the parsed options (unset options keep their defaults)."""
    values = {name: getattr(args, name) for name in design_class.input_parameters()
              if getattr(args, name, None) is not None}
    for name in design_class.unused_circuit_values(values):  # named by its option
        flag = option_flag(name, design_class.param[name])
        shunt = values.get("shunt", design_class.param["shunt"].default)
        tuning = values.get("shunt_tuning", design_class.param["shunt_tuning"].default)
        raise ValueError(f"{flag} applies to manual tuning (--shunt-tuning manual); the "
                         f"{shunt.replace('_', '-')} shunt with {tuning} tuning does not use it")
    design = design_class(**values)
    design.validate()
    return design


class Terminated(BaseException):
    """SIGTERM or SIGHUP during a command: raised where the command is, so that a file being
    written is removed (:func:`_atomic`) before the program exits 128 + the signal."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _terminate_cleanly() -> None:
    """SIGTERM and SIGHUP raise :class:`Terminated` in the main thread (SIGINT already
    raises KeyboardInterrupt): a half-written output never stays behind."""
    import signal

    def raise_terminated(signum, frame):
        raise Terminated(signum)

    for signum in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(signum, raise_terminated)


class OutputError(ValueError):
    """An ``--output`` that cannot be written."""


def write_output(text, output: str | None) -> None:
    """Write ``text`` to ``output``, or to stdout without one. ``text`` may also be a function
    that writes to an open text file (``write(fh)``), for output too large to hold as one
    string.

    A file is written beside its target and renamed over it, so a failed write (a full
    disk, a missing folder) leaves an existing file as it was. A device or pipe is written
    to directly.
    """
    write = text if callable(text) else (lambda fh: fh.write(text))
    if output is None:
        write(sys.stdout)
        return
    _atomic(output, lambda path: _write_text(path, write))


def _write_text(path: str, write) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
    with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
        write(fh)
        fh.flush()
        if os.path.isfile(path):
            os.fsync(fh.fileno())


def _atomic(output: str, write_path) -> None:
    """Call ``write_path(path)`` on a file beside ``output`` and rename it over ``output``
    (a device or pipe is written directly); errors are :class:`OutputError`."""
    if output == "" or output.strip() != output:
        raise OutputError(f"--output must be a file path; got {quoted(output)}")
    target = os.path.abspath(output)
    folder = os.path.dirname(target)
    if os.path.isdir(target):
        raise OutputError(f"--output {output}: is a directory")
    if os.path.exists(target) and not os.path.isfile(target):
        # A device or pipe (/dev/stdout, /dev/null, a FIFO): written to, never replaced.
        try:
            write_path(target)
        except OSError as exc:
            raise OutputError(f"--output {output}: write failed ({exc.strerror})") from None
        return
    try:
        fd, tmp = tempfile.mkstemp(prefix=".vibring-", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise OutputError(f"--output {output}: cannot write there ({exc.strerror})") from None
    os.close(fd)
    try:
        write_path(tmp)
        if os.path.exists(target):
            os.chmod(tmp, os.stat(target).st_mode & 0o777)
        else:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except BaseException as exc:  # nothing half-written is left behind, whatever failed
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if not isinstance(exc, OSError):
            raise
        raise OutputError(f"--output {output}: write failed ({exc.strerror}); the file was "
                          "not changed") from None


#: A ring file is small (a dozen numbers); a larger one is refused unread.
RING_FILE_MAX_BYTES = 1_000_000


def read_ring_json(path: str) -> dict:
    """The JSON object of a ring file (``ring``, optionally ``driveline`` and
    ``reference_hz``), bounded in size; ``ValueError`` (one line) naming the file."""
    import json

    try:
        with open(path, "rb") as fh:
            raw = fh.read(RING_FILE_MAX_BYTES + 1)
    except OSError as exc:
        raise ValueError(f"--ring {path}: cannot read it ({exc.strerror})") from None
    if len(raw) > RING_FILE_MAX_BYTES:
        raise ValueError(f"--ring {path}: larger than {RING_FILE_MAX_BYTES} bytes; a ring "
                         "file holds a dozen numbers")
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise ValueError(f"--ring {path}: not JSON ({str(exc)[:80]})") from None
    if not isinstance(data, dict) or "ring" not in data:
        raise ValueError(f"--ring {path}: a ring file is a JSON object with a 'ring' entry "
                         "(and optionally 'driveline', 'reference_hz')")
    return data


def ring_from_args(args):
    """``(Ring, Driveline, reference_hz, settings)`` of ``--ring FILE``: the file's ring (and
    driveline, else the driveline options), the grid and ratings from the other options.

    A ring file is a JSON object with ``ring`` (the parts, SI: :class:`vibring_core.Ring`),
    optionally ``driveline`` (:class:`vibring_core.Driveline`) and ``reference_hz``; the JSON
    of ``vibring spectra`` is one. ``ValueError`` (one line) for anything else."""
    from vibring_core.ring import Driveline, Ring

    cls = args.design_class
    given = [n for n in cls.input_parameters() if getattr(args, n, None) is not None]
    for name in given:
        if name in RING_REPLACES:
            raise ValueError(f"{option_flag(name, cls.param[name])} is a design input; the "
                             f"ring of --ring is given by its parts (leave the option out, "
                             f"or change the ring file)")
    path = args.ring
    data = read_ring_json(path)
    line_options = {n: getattr(args, n) for n in DRIVELINE_INPUTS
                    if getattr(args, n, None) is not None}
    if "driveline" in data and line_options:
        name = next(iter(line_options))
        raise ValueError(f"{option_flag(name, cls.param[name])}: the ring file {path} gives "
                         "the driveline; give it in one place (edit the file's 'driveline', "
                         "or remove it)")
    try:
        ring = Ring.from_dict(data["ring"])
        if "driveline" in data:
            line = Driveline.from_dict(data["driveline"])
        else:
            line = Driveline(**{n: line_options.get(n, cls.param[n].default)
                                for n in DRIVELINE_INPUTS})
    except TypeError as exc:
        raise ValueError(f"--ring {path}: {exc}") from None
    except ValueError as exc:
        raise ValueError(f"--ring {path}: {exc}") from None
    reference = data.get("reference_hz")
    if reference is not None:
        from vibring_core.validation import check_scalar

        reference = check_scalar("reference_hz", reference, 0.0, None)
    settings = {n: getattr(args, n) for n in given if n not in DRIVELINE_INPUTS}
    return ring, line, reference, settings


def spectra_from_args(args):
    """The spectra the options ask for: of ``--ring``'s ring, else of the design."""
    from vibring_core.study import compute_spectra, ring_spectra

    if getattr(args, "ring", None) is None:
        return compute_spectra(design_from_args(args, args.design_class))
    ring, line, reference, settings = ring_from_args(args)
    args.design_class(**settings).validate()  # the grid's and ratings' own rules
    return ring_spectra(ring, line, settings=settings, reference_hz=reference)


def _cmd_spectra(args) -> int:
    from vibring_core.export import spectra_csv, spectra_json

    spectra = spectra_from_args(args)
    text = spectra_csv(spectra) if args.format == "csv" else spectra_json(spectra) + "\n"
    write_output(text, args.output)
    return 0


def _cmd_check(args) -> int:
    from vibring_core.checks import design_checks
    from vibring_core.export import checks_json, checks_text

    if getattr(args, "ring", None) is None:
        checks = design_checks(design_from_args(args, args.design_class))
    else:
        from vibring_core.checks import spectra_checks

        checks = spectra_checks(spectra_from_args(args))
    write_output(checks_text(checks) if args.format == "text" else checks_json(checks) + "\n",
                 args.output)
    return EXIT_CHECK_FAILED if any(c.status == "fail" for c in checks) else 0


def _cmd_report(args) -> int:
    from vibring_core.checks import design_checks
    from vibring_core.study import compute_spectra

    from app.ui.report import report_html

    if getattr(args, "ring", None) is not None:  # a ring given by its parts
        from vibring_core.checks import spectra_checks

        spectra = spectra_from_args(args)
        write_output(report_html(args.design_class(), spectra, spectra_checks(spectra),
                                 given_ring=True), args.output)
        return 0
    design = design_from_args(args, args.design_class)
    spectra = compute_spectra(design)
    write_output(report_html(design, spectra, design_checks(design, spectra)), args.output)
    return 0


def _cmd_sweep(args) -> int:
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
        _atomic(output, lambda path: _netcdf(dataset, path))
        return 0
    write_output(result.to_csv, output)
    return 0


def _netcdf(dataset, path: str) -> None:
    try:
        dataset.to_netcdf(path)
    except (ImportError, ValueError) as exc:  # no netCDF engine (netCDF4, h5netcdf, scipy)
        raise MissingDependency(f"writing .nc needs a netCDF engine: pip install netCDF4 "
                                f"or scipy ({exc})") from None


def _spread(text: str):
    """``NAME=KIND:WIDTH`` or ``NAME=KIND:WIDTH:absolute`` → (name, spread). A relative
    width is a fraction (``0.05``) or a percentage (``5%``); a fraction over 1 is refused as
    ambiguous (``5`` would be 500 %), never taken silently."""
    name, _, rest = text.partition("=")
    parts = rest.split(":")
    if not name or len(parts) not in (2, 3):
        raise argparse.ArgumentTypeError(f"must be NAME=KIND:WIDTH[:absolute]; got "
                                         f"{quoted(text)}")
    absolute = len(parts) == 3 and parts[2] == "absolute"
    raw = parts[1].strip()
    percent = raw.endswith("%")
    if percent and absolute:
        raise argparse.ArgumentTypeError(f"an absolute width is in the input's SI unit, not "
                                         f"%; got {quoted(text)}")
    try:
        width = parse_number(raw[:-1] if percent else raw)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"width {exc}") from None
    if percent:
        width /= 100.0
    elif not absolute and width > 1.0:
        raise argparse.ArgumentTypeError(
            f"{quoted(text)}: a relative width of {raw} is {width * 100:g} %; write "
            f"{raw}% for {raw} %, or {width / 100:g} (a fraction); a relative width over 1 "
            "is refused as ambiguous")
    return name.strip(), (parts[0], width, *parts[2:])


def _bound(text: str):
    """``NAME=LOW:HIGH`` → (name, (low, high))."""
    name, _, rest = text.partition("=")
    parts = rest.split(":")
    if not name or len(parts) != 2:
        raise argparse.ArgumentTypeError(f"must be NAME=LOW:HIGH; got {quoted(text)}")
    try:
        return name.strip(), (parse_number(parts[0]), parse_number(parts[1]))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"bound {exc}") from None


def _target(text: str):
    """``METRIC<=VALUE`` or ``METRIC>=VALUE`` → (metric, (kind, value))."""
    for op, kind in (("<=", "max"), (">=", "min")):
        if op in text:
            name, _, value = text.partition(op)
            try:
                number = parse_number(value)
            except ValueError as exc:
                raise argparse.ArgumentTypeError(f"target {exc}") from None
            if not math.isfinite(number):
                raise argparse.ArgumentTypeError(f"target must be a finite number; got "
                                                 f"{quoted(value.strip())}")
            return name.strip(), (kind, number)
    raise argparse.ArgumentTypeError(f"must be METRIC<=VALUE or METRIC>=VALUE; got "
                                     f"{quoted(text)}")


def _json(data) -> str:
    import json

    import numpy as np

    def clean(x):
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if isinstance(x, np.ndarray):
            return clean(x.tolist())
        if isinstance(x, (np.floating, float)):
            return None if not np.isfinite(x) else float(x)
        if isinstance(x, np.integer):
            return int(x)
        return x
    return json.dumps(clean(data), indent=1, allow_nan=False) + "\n"


def _cmd_tolerance(args) -> int:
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
    write_output(_json(out), args.output)
    return 0


def _cmd_optimise(args) -> int:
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
        write_output(_json({"inputs": design.inputs(), "free": list(free), **result}),
                     args.output)
        return 0
    r = optimise(design, free=free, objective=args.objective,
                 constraints=None if args.unconstrained else "checks",
                 bounds=dict(args.bound or []) or None, seed=args.seed,
                 targets=dict(args.target or []) or None)
    write_output(_json({
        "inputs": design.inputs(), "free": list(free), "objective": r.objective,
        "value": r.value, "feasible": r.feasible, "evaluations": r.evaluations,
        "at_bounds": r.at_bounds, "binding": list(r.binding),
        "bounds": {k: list(v) for k, v in r.record["bounds"].items()},
        "targets": {k: list(v) for k, v in (r.record["targets"] or {}).items()},
        "seed": r.record["seed"], "design": r.design.inputs(),
    }), args.output)
    return 0 if r.feasible else EXIT_CHECK_FAILED


def _cmd_front(args) -> int:
    from vibring_core.front import front

    design = design_from_args(args, args.design_class)
    free = tuple(n.strip() for n in args.free.split(",") if n.strip())
    objectives = tuple(n.strip() for n in args.objectives.split(",") if n.strip())
    result = front(design, free=free, objectives=objectives, n=args.n,
                   bounds=dict(args.bound or []) or None, seed=args.seed)
    write_output(result.to_csv, args.output)
    return 0


def _cmd_sobol(args) -> int:
    from vibring_core.global_sensitivity import sobol_indices

    design = design_from_args(args, args.design_class)
    if not args.spread:
        raise ValueError("--spread: give at least one tolerance, e.g. capacitance=normal:0.05")
    try:
        result = sobol_indices(design, dict(args.spread), n=args.n, seed=args.seed)
    except ImportError as exc:
        raise MissingDependency(str(exc)) from None
    write_output(_json({"inputs": design.inputs(), **result.to_dict()}), args.output)
    return 0


def _cmd_identify(args) -> int:
    from app.loadframe_cli import fit_from_args

    write_output(_json(fit_from_args(args, read_ring_json).to_dict()), args.output)
    return 0


def _cmd_test_report(args) -> int:
    from app.loadframe_cli import fit_from_args, loop_choice
    from app.ui.test_report import test_report_html

    loop = loop_choice(args.loop)
    design = design_from_args(args, args.design_class)
    fit = fit_from_args(args, read_ring_json)
    write_output(test_report_html(fit, design, loop), args.output)
    return 0


def _cmd_serve(args) -> int:
    from app.serve.server import serve  # Panel is imported only here

    origins = args.allow_websocket_origin
    if not origins and os.environ.get("VIBRING_ALLOWED_ORIGIN"):
        origins = [o.strip() for o in os.environ["VIBRING_ALLOWED_ORIGIN"].split(",")
                   if o.strip()]
    serve(port=args.port, address=args.address, allow_websocket_origin=origins,
          num_procs=args.num_procs, max_sessions=args.max_sessions,
          max_builds_per_client=args.max_builds_per_client,
          **({"use_xheaders": True} if args.use_xheaders else {}), **public_options(args))
    return 0


def public_options(args) -> dict:
    """``vibring serve``'s session-signing and authentication options as server options,
    checked first: a signed server needs ``$BOKEH_SECRET_KEY``, a login needs a cookie
    secret."""
    options: dict = {}
    if args.session_ids == "signed":
        key = os.environ.get("BOKEH_SECRET_KEY", "")
        if len(key) < 32:
            raise ValueError("--session-ids signed needs BOKEH_SECRET_KEY set to a secret of "
                             "at least 32 characters (bokeh secret makes one); got "
                             f"{len(key)} characters")
        options.update(sign_sessions=True, secret_key=key, generate_session_ids=True)
    for flag, value, instead in (("--cookie-secret", args.cookie_secret,
                                  "$BOKEH_COOKIE_SECRET or --cookie-secret-file"),
                                 ("--basic-auth", args.basic_auth if args.basic_auth and
                                  not os.path.isfile(args.basic_auth) else None,
                                  "$VIBRING_BASIC_AUTH or a JSON file of user → password"),
                                 ("--oauth-secret", args.oauth_secret,
                                  "$PANEL_OAUTH_SECRET")):
        if value:
            print(f"vibring: warning: {flag} on the command line can be read by every user "
                  f"of this machine (/proc/PID/cmdline); use {instead}", file=sys.stderr)
    cookie_secret = (args.cookie_secret or _secret_file(args.cookie_secret_file,
                                                        "--cookie-secret-file")
                     or os.environ.get("BOKEH_COOKIE_SECRET"))
    basic_auth = args.basic_auth or os.environ.get("VIBRING_BASIC_AUTH")
    oauth_secret = args.oauth_secret or os.environ.get("PANEL_OAUTH_SECRET")
    if basic_auth or args.oauth_provider:
        if not cookie_secret:
            raise ValueError("--basic-auth and --oauth-provider need --cookie-secret (or "
                             "BOKEH_COOKIE_SECRET)")
        options["cookie_secret"] = cookie_secret
    if basic_auth:
        options["basic_auth"] = basic_auth
    if args.oauth_provider:
        if not (args.oauth_key and oauth_secret):
            raise ValueError("--oauth-provider needs --oauth-key and --oauth-secret (or "
                             "PANEL_OAUTH_SECRET)")
        options.update(oauth_provider=args.oauth_provider, oauth_key=args.oauth_key,
                       oauth_secret=oauth_secret)
    return options


def _secret_file(path: str | None, flag: str) -> str | None:
    """The secret in the file at ``path`` (its first line), or ``None`` without a path."""
    if path is None:
        return None
    try:
        with open(path, encoding="utf-8") as fh:
            secret = fh.readline().strip()
    except OSError as exc:
        raise ValueError(f"{flag} {path}: cannot be read ({exc.strerror})") from None
    if not secret:
        raise ValueError(f"{flag} {path}: the file holds no secret on its first line")
    return secret


def _cmd_snapshot(args) -> int:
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


class MissingDependency(RuntimeError):
    """An optional dependency of one command is not installed."""


def _add_ring(parser) -> None:
    parser.add_argument("--ring", metavar="FILE", default=None,
                        help="evaluate the ring as built given by its parts in this JSON file "
                             "(docs/ring.md) instead of a design's targets")


def _add_output(parser, what: str) -> None:
    parser.add_argument("--output", metavar="FILE", default=None,
                        help=f"write {what} here (atomically: written beside it, then "
                        "renamed) instead of stdout")


def build_parser(design_class: type[Design] = Design) -> argparse.ArgumentParser:
    parser = _Parser(prog="vibring", description="Vibration-ring design explorer (NASA Seedling "
                     "Phase 1 report): spectra, design checks, the browser explorer.")
    parser.set_defaults(design_class=design_class)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    sp = sub.add_parser("spectra", help="Table 10 spectra as JSON or CSV")
    add_design_options(sp, design_class)
    sp.add_argument("--format", choices=("json", "csv"), default="json")
    _add_ring(sp)
    _add_output(sp, "the spectra")
    sp.set_defaults(func=_cmd_spectra)

    ck = sub.add_parser("check", help="design checks as JSON or a text table; exit status 1 "
                        "when any check fails")
    add_design_options(ck, design_class)
    ck.add_argument("--format", choices=("json", "text"), default="json")
    _add_ring(ck)
    _add_output(ck, "the checks")
    ck.set_defaults(func=_cmd_check)

    rp = sub.add_parser("report", help="a printable one-page HTML report: inputs, headline, "
                        "verdict and checks, the five plots")
    add_design_options(rp, design_class)
    _add_ring(rp)
    _add_output(rp, "the report")
    rp.set_defaults(func=_cmd_report)

    sw = sub.add_parser("sweep", help="metrics of every combination of the axes (CSV, or "
                        "netCDF for .nc with xarray); an axis is START:STOP:N or A,B,…")
    add_design_options(sw, design_class, axes=True)
    _add_output(sw, "the table (CSV; .nc: netCDF)")
    sw.add_argument("--scheduler", metavar="ADDRESS", default=None,
                    help="run the chunks on this dask.distributed scheduler "
                         "(tcp://host:8786); the result is the same")
    sw.set_defaults(func=_cmd_sweep)

    tl = sub.add_parser("tolerance", help="Monte Carlo of the built design under spreads: "
                        "the yield and metric percentiles (--bands: and the 5/50/95 %% bands), "
                        "as JSON")
    add_design_options(tl, design_class)
    tl.add_argument("--spread", action="append", type=_spread, metavar="NAME=KIND:WIDTH",
                    help="e.g. capacitance=normal:0.05 or capacitance=normal:5%% (relative: "
                         "a fraction or a percentage; add :absolute for the input's SI "
                         "unit); repeat")
    tl.add_argument("--n", type=_number(True, "[1, 1000000]"), default=1000)
    tl.add_argument("--seed", type=_integer_in(*SEED_RANGE), default=0)
    tl.add_argument("--target-peak-ft-db", type=_number(), default=None)
    tl.add_argument("--retune", action="store_true",
                    help="re-tune each unit's circuit by its rule to that unit's own parts "
                         "(default: the circuit's values fixed as built)")
    tl.add_argument("--bands", action="store_true",
                    help="add the 5/50/95 %% bands of FT [dB] and mean power [W] at every "
                         "frequency (frequency_hz, ft_db_bands, power_mean_w_bands; ~340 kB "
                         "at 2001 points); default: the yields and percentiles only (~2 kB)")
    _add_output(tl, "the JSON")
    tl.set_defaults(func=_cmd_tolerance)

    op = sub.add_parser("optimise", help="the best design over free inputs with every check "
                        "passing, as JSON; exit 1 if nothing feasible was found")
    add_design_options(op, design_class)
    op.add_argument("--free", default=",".join(design_class.optimiser_free()),
                    help="comma list of inputs")
    op.add_argument("--objective", default="peak_ft_db")
    op.add_argument("--bound", action="append", type=_bound, metavar="NAME=LOW:HIGH")
    op.add_argument("--target", action="append", type=_target, metavar="METRIC<=VALUE")
    op.add_argument("--seed", type=_integer_in(*SEED_RANGE), default=0)
    op.add_argument("--unconstrained", action="store_true", help="ignore the checks")
    op.add_argument("--robust", choices=("yield", "p95"), default=None,
                    help="optimise the builds under --spread instead: the yield (every check "
                         "passing, no warning) or the objective's 95th percentile; prints the "
                         "nominal and the robust optimum side by side")
    op.add_argument("--spread", action="append", type=_spread, metavar="NAME=KIND:WIDTH",
                    help="a tolerance of the robust search, as for tolerance; repeat")
    op.add_argument("--builds", type=_integer_in(50, 20000), default=500,
                    help="Monte Carlo builds a candidate of the robust search (common random "
                         "numbers: the same draws for every candidate)")
    _add_output(op, "the JSON")
    op.set_defaults(func=_cmd_optimise)

    fr = sub.add_parser("front", help="the designs no other beats on two or three objectives "
                        "at once (every check passing), as CSV")
    add_design_options(fr, design_class)
    fr.add_argument("--free", default=",".join(design_class.optimiser_free()),
                    help="comma list of inputs")
    fr.add_argument("--objectives", default="peak_ft_db,peak_power_mean_w",
                    help="two or three of peak_ft_db, ft_reduction_db, peak_power_mean_w, "
                         "frequency_shift")
    fr.add_argument("--n", type=_integer_in(64, 1_000_000), default=8192,
                    help="Sobol points of the first sample (then three rounds around the front)")
    fr.add_argument("--bound", action="append", type=_bound, metavar="NAME=LOW:HIGH")
    fr.add_argument("--seed", type=_integer_in(*SEED_RANGE), default=0)
    _add_output(fr, "the CSV")
    fr.set_defaults(func=_cmd_front)

    sb = sub.add_parser("sobol", help="which tolerance to tighten: first-order and total "
                        "Sobol indices of the peak FT and the yield under spreads, as JSON "
                        "(needs SALib: pip install 'vibring[explore]')")
    add_design_options(sb, design_class)
    sb.add_argument("--spread", action="append", type=_spread, metavar="NAME=KIND:WIDTH",
                    help="as for tolerance; repeat")
    sb.add_argument("--n", type=_integer_in(64, 65536), default=1024,
                    help="Saltelli base samples, a power of two (n·(D+2) builds)")
    sb.add_argument("--seed", type=_integer_in(*SEED_RANGE), default=0)
    _add_output(sb, "the JSON")
    sb.set_defaults(func=_cmd_sobol)

    from app.loadframe_cli import add_parsers as add_loadframe

    add_loadframe(sub, _add_output, add_design_options, design_class, _cmd_identify,
                  _cmd_test_report)

    sv = sub.add_parser("serve", help="serve the explorer (Panel) at /")
    sv.add_argument("--port", type=_number(True, "[1, 65535]"), default=None,
                    help="default $VIBRING_PORT or 5006")
    sv.add_argument("--address", default="127.0.0.1")
    sv.add_argument("--allow-websocket-origin", action="append", metavar="HOST[:PORT]",
                    default=None, help="may be repeated; default $VIBRING_ALLOWED_ORIGIN "
                    "(comma-separated) or localhost and 127.0.0.1 on the port")
    sv.add_argument("--num-procs", type=_integer_in(1, max_num_procs()), default=1,
                    help=f"server processes, at most two per core ({max_num_procs()} here); "
                    "they end with the first")
    room = sv.add_argument_group("a room of users (see docs/deployment.md)")
    room.add_argument("--max-sessions", type=_number(True), default=None,
                      help="open sessions at most; beyond, a 'server busy' page that retries "
                      "(default 100)")
    room.add_argument("--max-builds-per-client", type=_number(True), default=None,
                      help="pages one client address may open per 10 s (default 8)")
    # Retired with the pages built ahead (every page is built at its join): still accepted,
    # so a script that passes it keeps working.
    room.add_argument("--no-spare", action="store_true", help=argparse.SUPPRESS)
    room.add_argument("--use-xheaders", action="store_true",
                      help="behind a proxy (docs/deploy/nginx.conf): the client's address "
                      "from its X-Real-Ip header, so the per-client limit counts clients, "
                      "not the proxy; bind to 127.0.0.1 so only the proxy reaches it")
    public = sv.add_argument_group("a public deployment (see docs/deployment.md)")
    public.add_argument("--session-ids", choices=("unsigned", "signed"), default="unsigned",
                        help="signed: session ids are signed with $BOKEH_SECRET_KEY, so only "
                        "this server's pages can open sessions")
    public.add_argument("--basic-auth", metavar="PASSWORD_OR_FILE", default=None,
                        help="Panel's basic authentication: one password, or a JSON file "
                        "of user → password (needs --cookie-secret)")
    public.add_argument("--cookie-secret", default=None,
                        help="secret for Panel's login cookies; better $BOKEH_COOKIE_SECRET "
                        "or --cookie-secret-file (a command line is readable by all users)")
    public.add_argument("--cookie-secret-file", metavar="PATH", default=None,
                        help="a file whose first line is the cookie secret")
    public.add_argument("--oauth-provider", default=None,
                        help="Panel's OAuth provider (github, google, azure, generic, ...) "
                        "with --oauth-key, --oauth-secret and --cookie-secret")
    public.add_argument("--oauth-key", default=None)
    public.add_argument("--oauth-secret", default=None)
    sv.set_defaults(func=_cmd_serve)

    sn = sub.add_parser("snapshot", help="render the dashboard in headless Chromium to "
                        "DIR/explorer.png, with the spectra JSON beside it")
    add_design_options(sn, design_class)
    sn.add_argument("--output", metavar="DIR", required=True)
    sn.add_argument("--width", type=_number(True), default=1600)
    sn.add_argument("--height", type=_number(True), default=1000)
    sn.set_defaults(func=_cmd_snapshot)
    return parser


def _join_negative_values(parser: argparse.ArgumentParser, argv: list[str]) -> list[str]:
    """``--kappa -inf`` as ``--kappa=-inf``: argparse would read ``-inf`` as an option and say
    "expected one argument"."""
    out, i = [], 0
    while i < len(argv):
        arg = argv[i]
        if (arg.startswith("--") and "=" not in arg and i + 1 < len(argv)
                and argv[i + 1].startswith("-") and not argv[i + 1].startswith("--")
                and len(argv[i + 1]) > 1):
            out.append(f"{arg}={argv[i + 1]}")
            i += 2
            continue
        out.append(arg)
        i += 1
    return out


#: ``vibring serve`` runs on a C allocator that hands freed memory back. On Python's own
#: (pymalloc) a closed session's memory stays in partly used arenas: 30 sessions opened and
#: closed left the server at 176 MB from 106 MB 45 s later. On glibc's ``malloc`` (trimmed
#: after each collection) it was 96 MB, but freeing a closed session took 2.5 times as long
#: (a collection of five: 645 ms against 260 ms) and joins ~10 % longer; on jemalloc (Debian's
#: ``libjemalloc2``) with a purging thread, 112 MB (and 141 MB with everyone, against 226),
#: 304 ms, and joins as fast as pymalloc. So: jemalloc where it is installed, else glibc's.
#: Set ``PYTHONMALLOC`` yourself to choose another (nothing here is changed then).
SERVER_ALLOCATOR = "malloc"
JEMALLOC_CONF = "background_thread:true,dirty_decay_ms:1000,muzzy_decay_ms:0"


def server_environment(environ: dict, jemalloc: str | None) -> dict | None:
    """The environment ``vibring serve`` runs in (``None``: as it is): ``PYTHONMALLOC`` set
    to :data:`SERVER_ALLOCATOR`, and ``jemalloc`` (a library name or path, if installed)
    preloaded with :data:`JEMALLOC_CONF` unless the environment sets its own."""
    if environ.get("PYTHONMALLOC"):
        return None
    env = {**environ, "PYTHONMALLOC": SERVER_ALLOCATOR}
    preload = environ.get("LD_PRELOAD", "")
    if jemalloc and "jemalloc" not in preload:
        env["LD_PRELOAD"] = f"{preload} {jemalloc}".strip()
        env.setdefault("MALLOC_CONF", JEMALLOC_CONF)
    return env


def _serve_on_system_allocator() -> None:
    """Run this same command again (the same process) in :func:`server_environment`: the
    allocator is chosen only when a program starts."""
    import ctypes.util

    env = server_environment(dict(os.environ), ctypes.util.find_library("jemalloc"))
    if env is None:
        return
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(sys.executable, [sys.executable, *sys.orig_argv[1:]], env)


def main(argv: list[str] | None = None, design_class: type[Design] = Design) -> int:
    parser = build_parser(design_class)
    command_line = argv is None  # the program itself, not a call from Python
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = parser.parse_args(_join_negative_values(parser, argv))
    except SystemExit as exc:  # argparse: usage errors (2) and --help (0)
        return int(exc.code or 0)
    if command_line and args.func is _cmd_serve:
        _serve_on_system_allocator()
    if args.func is not _cmd_serve:  # the server stops on its own signals (app.serve.server)
        _terminate_cleanly()
    try:
        return args.func(args)
    except Terminated as exc:
        print(f"vibring: stopped by signal {exc.signum}; nothing half-written was left",
              file=sys.stderr)
        return 128 + exc.signum
    except (ValueError, MissingDependency) as exc:  # bad input, OutputError included
        print(f"vibring: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # the reader stopped early (`| head`): not an error of ours
        try:  # Python's advice: no second BrokenPipeError when stdout is flushed at exit
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except OSError:
            pass
        return 0
    except MemoryError:  # the bounds above keep every documented size well inside 24 GB
        print("vibring: error: out of memory: this machine cannot hold the job; ask for "
              "fewer builds, points or designs", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # never a traceback on a user's terminal
        print(f"vibring: internal error: {type(exc).__name__}: {exc} (please report it)",
              file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
