"""The ``vibring`` command line: spectra and checks without a browser; serve and snapshot.

Exit codes: 0 success, 2 bad input (one line on stderr naming the parameter, its valid range
and the value), 1 an unexpected failure.
"""

from __future__ import annotations

import argparse
import sys

from ._validation import format_range
from .design import Design

#: CLI option → Design parameter.
DESIGN_OPTIONS = (
    ("--kappa", "kappa", float, "K"), ("--alpha", "alpha", float, "A"),
    ("--beta", "beta", float, "B"), ("--link-angle", "link_angle", float, "DEG"),
    ("--f-nb", "f_nb", float, "HZ"), ("--k-b", "k_b", float, "N_PER_M"),
    ("--eta-b", "eta_b", float, "ETA"), ("--f-in", "f_in", float, "N"),
    ("--f-min", "f_min", float, "HZ"), ("--f-max", "f_max", float, "HZ"),
    ("--points", "points", int, "N"), ("--capacitance", "capacitance", float, "F"),
    ("--rated-voltage", "rated_voltage", float, "V"),
    ("--deflection-ratio", "deflection_ratio", float, "X_OVER_A"),
)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit code 2, no usage dump
        self.exit(2, f"vibring: error: {message}\n")


def _number(kind, valid_range: str = ""):
    def parse(text):
        try:
            return kind(text)
        except ValueError:
            what = "an integer" if kind is int else "a number"
            where = f" in {valid_range}" if valid_range else ""
            raise argparse.ArgumentTypeError(f"must be {what}{where}; got {text!r}") from None
    parse.__name__ = kind.__name__
    return parse


def add_design_options(parser: argparse.ArgumentParser) -> None:
    """Add one option per design input, with the Design's default and doc as help."""
    group = parser.add_argument_group("design (SI units; defaults are the report's study)")
    for flag, name, kind, metavar in DESIGN_OPTIONS:
        p = Design.param[name]
        valid = format_range(*p.bounds, p.inclusive_bounds)
        group.add_argument(flag, dest=name, type=_number(kind, valid), metavar=metavar,
                           default=None,
                           help=f"{p.doc} Default: {p.default}.")


def design_from_args(args: argparse.Namespace) -> Design:
    """A validated Design from the parsed options (unset options keep their defaults)."""
    values = {name: getattr(args, name) for _, name, _, _ in DESIGN_OPTIONS
              if getattr(args, name, None) is not None}
    design = Design(**values)
    design.validate()
    return design


def _write(text: str, output: str | None) -> None:
    if output:
        with open(output, "w", encoding="utf-8") as fh:
            fh.write(text)
    else:
        sys.stdout.write(text)


def _cmd_spectra(args) -> None:
    from .export import spectra_csv, spectra_json
    from .study import compute_spectra

    spectra = compute_spectra(design_from_args(args))
    text = spectra_csv(spectra) if args.format == "csv" else spectra_json(spectra) + "\n"
    _write(text, args.output)


def _cmd_check(args) -> None:
    from .checks import design_checks
    from .export import checks_json, checks_text

    checks = design_checks(design_from_args(args))
    _write(checks_text(checks) if args.format == "text" else checks_json(checks) + "\n",
           args.output)


def _cmd_serve(args) -> None:
    import os

    from app.server import serve  # the UI lives outside the core, imported only here

    origins = args.allow_websocket_origin
    if not origins and os.environ.get("VIBRING_ALLOWED_ORIGIN"):
        origins = [o.strip() for o in os.environ["VIBRING_ALLOWED_ORIGIN"].split(",") if o.strip()]
    serve(port=args.port, address=args.address, allow_websocket_origin=origins,
          num_procs=args.num_procs)


def _cmd_snapshot(args) -> None:
    from app.snapshot import snapshot

    paths = snapshot(design_from_args(args), args.output, width=args.width, height=args.height)
    for path in paths:
        print(path)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="vibring", description="Vibration-ring design explorer (NASA Seedling "
                     "Phase 1 report): spectra, design checks, the browser explorer.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    sp = sub.add_parser("spectra", help="Table 10 spectra as JSON or CSV")
    add_design_options(sp)
    sp.add_argument("--format", choices=("json", "csv"), default="json")
    sp.add_argument("--output", metavar="FILE", help="write here instead of stdout")
    sp.set_defaults(func=_cmd_spectra)

    ck = sub.add_parser("check", help="design checks as JSON or a text table")
    add_design_options(ck)
    ck.add_argument("--format", choices=("json", "text"), default="json")
    ck.add_argument("--output", metavar="FILE", help="write here instead of stdout")
    ck.set_defaults(func=_cmd_check)

    sv = sub.add_parser("serve", help="serve the explorer (Panel) at /")
    sv.add_argument("--port", type=_number(int, "[1, 65535]"), default=None,
                    help="default $VIBRING_PORT or 5006")
    sv.add_argument("--address", default="127.0.0.1")
    sv.add_argument("--allow-websocket-origin", action="append", metavar="HOST[:PORT]",
                    default=None, help="may be repeated; default $VIBRING_ALLOWED_ORIGIN "
                    "(comma-separated) or localhost and 127.0.0.1 on the port")
    sv.add_argument("--num-procs", type=_number(int), default=1)
    sv.set_defaults(func=_cmd_serve)

    sn = sub.add_parser("snapshot", help="render the dashboard in headless Chromium to "
                        "DIR/explorer.png, with the spectra JSON beside it")
    add_design_options(sn)
    sn.add_argument("--output", metavar="DIR", required=True)
    sn.add_argument("--width", type=_number(int), default=1600)
    sn.add_argument("--height", type=_number(int), default=1000)
    sn.set_defaults(func=_cmd_snapshot)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: usage errors (2) and --help (0)
        return int(exc.code or 0)
    try:
        args.func(args)
    except ValueError as exc:
        print(f"vibring: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"vibring: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
