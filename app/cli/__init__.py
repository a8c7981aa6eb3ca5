"""The ``vibring`` command line: spectra and checks without a browser; serve and snapshot.

This is the top layer, the one package that knows both the core and the explorer: ``spectra``
and ``check`` need numpy and param only, and the explorer (Panel, Bokeh, Playwright) is
imported only by ``serve``, ``snapshot`` and the printable reports. Here: the parser and
``main``; :mod:`~app.cli.options` (the options and their checks), :mod:`~app.cli.commands`
(what each command does), :mod:`~app.cli.output` (writing, exit codes),
:mod:`~app.cli.serving` (``vibring serve``'s options and allocator) and
:mod:`~app.cli.loadframe` (``identify``, ``test-report``).

Exit codes: 0 success; 1 ``vibring check`` found a failed check; 2 bad input or an output
that cannot be written (one line on stderr naming the parameter or option, its valid range
and the value); 3 an unexpected internal error (one line, no traceback).
"""

from __future__ import annotations

import argparse
import os
import sys

from vibring_core.design import Design
from vibring_core.units import ENGINEERING

from app.cli import commands
from app.cli.options import (SEED_RANGE, Parser, add_design_options, add_output, add_ring,
                             units_option,
                             bound_option, integer_option, number_option, spread_option,
                             target_option)
from app.cli.output import (EXIT_BAD_INPUT, EXIT_INTERNAL, MissingDependency, Terminated,
                            terminate_cleanly)
from app.cli.serving import cmd_serve, max_num_procs, serve_on_system_allocator
from app.cli.serving import server_environment  # noqa: F401 (public: the server's allocator)


def build_parser(design_class: type[Design] = Design) -> argparse.ArgumentParser:
    parser = Parser(prog="vibring", description="Vibration-ring design explorer (NASA Seedling "
                     "Phase 1 report): spectra, design checks, the browser explorer.")
    parser.set_defaults(design_class=design_class)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)

    def add_units(p, what: str) -> None:
        p.add_argument("--units", type=units_option, default=ENGINEERING,
                       metavar="{engineering,SI}",
                       help=f"the unit system of {what}: engineering (N/µm, µF, mW, %%; the "
                       "explorer's default) or SI")

    sp = sub.add_parser("spectra", help="Table 10 spectra as JSON or CSV")
    add_design_options(sp, design_class)
    sp.add_argument("--format", choices=("json", "csv"), default="json")
    add_ring(sp)
    add_output(sp, "the spectra")
    sp.set_defaults(func=commands.cmd_spectra)

    ck = sub.add_parser("check", help="design checks as JSON or a text table; exit status 1 "
                        "when any check fails")
    add_design_options(ck, design_class)
    ck.add_argument("--format", choices=("json", "text"), default="json")
    add_units(ck, "the text table (JSON is always SI)")
    add_ring(ck)
    add_output(ck, "the checks")
    ck.set_defaults(func=commands.cmd_check)

    rp = sub.add_parser("report", help="a printable one-page HTML report: inputs, headline, "
                        "verdict and checks, the five plots")
    add_design_options(rp, design_class)
    add_units(rp, "the report")
    add_ring(rp)
    add_output(rp, "the report")
    rp.set_defaults(func=commands.cmd_report)

    sw = sub.add_parser("sweep", help="metrics of every combination of the axes (CSV, or "
                        "netCDF for .nc with xarray); an axis is START:STOP:N or A,B,…")
    add_design_options(sw, design_class, axes=True)
    add_output(sw, "the table (CSV; .nc: netCDF)")
    sw.add_argument("--scheduler", metavar="ADDRESS", default=None,
                    help="run the chunks on this dask.distributed scheduler "
                         "(tcp://host:8786); the result is the same")
    sw.set_defaults(func=commands.cmd_sweep)

    tl = sub.add_parser("tolerance", help="Monte Carlo of the built design under spreads: "
                        "the yield and metric percentiles (--bands: and the 5/50/95 %% bands), "
                        "as JSON")
    add_design_options(tl, design_class)
    tl.add_argument("--spread", action="append", type=spread_option, metavar="NAME=KIND:WIDTH",
                    help="e.g. capacitance=normal:0.05 or capacitance=normal:5%% (relative: "
                         "a fraction or a percentage; add :absolute for the input's SI "
                         "unit); repeat")
    tl.add_argument("--n", type=number_option(True, "[1, 1000000]"), default=1000)
    tl.add_argument("--seed", type=integer_option(*SEED_RANGE), default=0)
    tl.add_argument("--target-peak-ft-db", type=number_option(), default=None)
    tl.add_argument("--retune", action="store_true",
                    help="re-tune each unit's circuit by its rule to that unit's own parts "
                         "(default: the circuit's values fixed as built)")
    tl.add_argument("--bands", action="store_true",
                    help="add the 5/50/95 %% bands of FT [dB] and mean power [W] at every "
                         "frequency (frequency_hz, ft_db_bands, power_mean_w_bands; ~340 kB "
                         "at 2001 points); default: the yields and percentiles only (~2 kB)")
    add_output(tl, "the JSON")
    tl.set_defaults(func=commands.cmd_tolerance)

    op = sub.add_parser("optimise", help="the best design over free inputs with every check "
                        "passing, as JSON; exit 1 if nothing feasible was found")
    add_design_options(op, design_class)
    op.add_argument("--free", default=",".join(design_class.optimiser_free()),
                    help="comma list of inputs")
    op.add_argument("--objective", default="peak_ft_db")
    op.add_argument("--bound", action="append", type=bound_option, metavar="NAME=LOW:HIGH")
    op.add_argument("--target", action="append", type=target_option, metavar="METRIC<=VALUE")
    op.add_argument("--seed", type=integer_option(*SEED_RANGE), default=0)
    op.add_argument("--unconstrained", action="store_true", help="ignore the checks")
    op.add_argument("--robust", choices=("yield", "p95"), default=None,
                    help="optimise the builds under --spread instead: the yield (every check "
                         "passing, no warning) or the objective's 95th percentile; prints the "
                         "nominal and the robust optimum side by side")
    op.add_argument("--spread", action="append", type=spread_option, metavar="NAME=KIND:WIDTH",
                    help="a tolerance of the robust search, as for tolerance; repeat")
    op.add_argument("--builds", type=integer_option(50, 20000), default=500,
                    help="Monte Carlo builds a candidate of the robust search (common random "
                         "numbers: the same draws for every candidate)")
    add_output(op, "the JSON")
    op.set_defaults(func=commands.cmd_optimise)

    fr = sub.add_parser("front", help="the designs no other beats on two or three objectives "
                        "at once (every check passing), as CSV")
    add_design_options(fr, design_class)
    fr.add_argument("--free", default=",".join(design_class.optimiser_free()),
                    help="comma list of inputs")
    fr.add_argument("--objectives", default="peak_ft_db,peak_power_mean_w",
                    help="two or three of peak_ft_db, ft_reduction_db, peak_power_mean_w, "
                         "frequency_shift")
    fr.add_argument("--n", type=integer_option(64, 1_000_000), default=8192,
                    help="Sobol points of the first sample (then three rounds around the front)")
    fr.add_argument("--bound", action="append", type=bound_option, metavar="NAME=LOW:HIGH")
    fr.add_argument("--seed", type=integer_option(*SEED_RANGE), default=0)
    add_output(fr, "the CSV")
    fr.set_defaults(func=commands.cmd_front)

    sb = sub.add_parser("sobol", help="which tolerance to tighten: first-order and total "
                        "Sobol indices of the peak FT and the yield under spreads, as JSON "
                        "(needs SALib: pip install 'vibring[explore]')")
    add_design_options(sb, design_class)
    sb.add_argument("--spread", action="append", type=spread_option, metavar="NAME=KIND:WIDTH",
                    help="as for tolerance; repeat")
    sb.add_argument("--n", type=integer_option(64, 65536), default=1024,
                    help="Saltelli base samples, a power of two (n·(D+2) builds)")
    sb.add_argument("--seed", type=integer_option(*SEED_RANGE), default=0)
    add_output(sb, "the JSON")
    sb.set_defaults(func=commands.cmd_sobol)

    from app.cli.loadframe import add_parsers as add_loadframe

    add_loadframe(sub, add_output, add_design_options, design_class, commands.cmd_identify,
                  commands.cmd_test_report)

    sv = sub.add_parser("serve", help="serve the explorer (Panel) at /")
    sv.add_argument("--port", type=number_option(True, "[1, 65535]"), default=None,
                    help="default $VIBRING_PORT or 5006")
    sv.add_argument("--address", default="127.0.0.1")
    sv.add_argument("--allow-websocket-origin", action="append", metavar="HOST[:PORT]",
                    default=None, help="may be repeated; default $VIBRING_ALLOWED_ORIGIN "
                    "(comma-separated) or localhost and 127.0.0.1 on the port")
    sv.add_argument("--num-procs", type=integer_option(1, max_num_procs()), default=1,
                    help=f"server processes, at most two per core ({max_num_procs()} here); "
                    "they end with the first")
    room = sv.add_argument_group("a room of users (see docs/deployment.md)")
    room.add_argument("--max-sessions", type=number_option(True), default=None,
                      help="open sessions at most; beyond, a 'server busy' page that retries "
                      "(default 100)")
    room.add_argument("--max-builds-per-client", type=number_option(True), default=None,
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
    sv.set_defaults(func=cmd_serve)

    sn = sub.add_parser("snapshot", help="render the dashboard in headless Chromium to "
                        "DIR/explorer.png, with the spectra JSON beside it")
    add_design_options(sn, design_class)
    sn.add_argument("--output", metavar="DIR", required=True)
    sn.add_argument("--width", type=number_option(True), default=1600)
    sn.add_argument("--height", type=number_option(True), default=1000)
    sn.set_defaults(func=commands.cmd_snapshot)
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


def main(argv: list[str] | None = None, design_class: type[Design] = Design) -> int:
    parser = build_parser(design_class)
    command_line = argv is None  # the program itself, not a call from Python
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = parser.parse_args(_join_negative_values(parser, argv))
    except SystemExit as exc:  # argparse: usage errors (2) and --help (0)
        return int(exc.code or 0)
    if command_line and args.func is cmd_serve:
        serve_on_system_allocator()
    if args.func is not cmd_serve:  # the server stops on its own signals (app.serve.server)
        terminate_cleanly()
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
