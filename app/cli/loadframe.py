"""``vibring identify`` and ``vibring test-report``: load-frame records in, the prototype's
parts out (:mod:`vibring_core.loadframe`). Their options and the fit; :mod:`app.cli` runs
them (this module never imports it: the helpers it needs are handed in)."""

from __future__ import annotations

import math


def _free(text: str | None) -> list[str] | None:
    if text is None:
        return None
    return [n.strip() for n in text.split(",") if n.strip()]


def _start(args, read_ring_json):
    """``(start ring or None, driveline or None)`` of ``--ring``."""
    if args.ring is None:
        return None, None
    from vibring_core.ring import Driveline, Ring

    data = read_ring_json(args.ring)
    try:
        ring = Ring.from_dict(data["ring"])
        line = Driveline.from_dict(data["driveline"]) if "driveline" in data else None
    except (TypeError, ValueError) as exc:
        raise ValueError(f"--ring {args.ring}: {exc}") from None
    return ring, line


def fit_from_args(args, read_ring_json):
    """The :class:`~vibring_core.loadframe.Identification` of the command's records
    (``read_ring_json``: the CLI's bounded reader of ``--ring``)."""
    from vibring_core.loadframe import identify, read_records

    start, line = _start(args, read_ring_json)
    records = read_records(args.records)
    return identify(records, free=_free(args.free), start=start, driveline=line)


def loop_choice(text: str | None) -> tuple[str, float] | None:
    if text is None:
        return None
    source, sep, freq = text.rpartition(":")
    try:
        f = float(freq)
    except ValueError:
        f = math.nan
    if not sep or not source or not (math.isfinite(f) and f > 0):
        raise ValueError(f"--loop must be FILE:HZ (a record's file name and a dwell's "
                         f"frequency > 0); got {text[:60]!r}")
    return source, f


def add_parsers(sub, add_output, add_design_options, design_class, identify_cmd,
                test_report_cmd) -> None:
    """The two commands on the ``vibring`` parser's subcommands ``sub`` (run by the CLI's
    ``identify_cmd`` and ``test_report_cmd``); the test report's design options give the
    design intent the prototype is compared with."""
    from vibring_core.loadframe import FREE_PARTS

    help_free = (f"the parts to identify, of {','.join(FREE_PARTS)} (default all; the others "
                 "keep the --ring start's values)")
    help_ring = ("a ring file (JSON, as --ring of spectra): the first guess and fixed parts, "
                 "its circuit and driveline for the calibrated ring")
    idf = sub.add_parser("identify", help="the ring's parts from load-frame test records "
                         "(CSV or TDMS), with their standard errors, as JSON; a ring file "
                         "for spectra/check/report --ring")
    idf.add_argument("records", nargs="+", metavar="FILE", help="one test per file")
    idf.add_argument("--free", default=None, metavar="NAME,...", help=help_free)
    idf.add_argument("--ring", default=None, metavar="FILE", help=help_ring)
    add_output(idf, "the fit")
    idf.set_defaults(func=identify_cmd)

    tr = sub.add_parser("test-report", help="a printable HTML page of a load-frame campaign: "
                        "measured vs fitted, a hysteresis loop, dwell quality, the parts ±, "
                        "the design consequence")
    tr.add_argument("records", nargs="+", metavar="FILE", help="one test per file")
    add_design_options(tr, design_class)
    tr.add_argument("--free", default=None, metavar="NAME,...", help=help_free)
    tr.add_argument("--ring", default=None, metavar="FILE", help=help_ring)
    tr.add_argument("--loop", default=None, metavar="FILE:HZ",
                    help="the dwell whose hysteresis loop is drawn (default: the ring test's "
                         "dwell of the largest loss factor)")
    add_output(tr, "the page")
    tr.set_defaults(func=test_report_cmd)
