"""The ``vibring`` options: one per design input (with its unit or without), sweep axes,
spreads, bounds and targets, ``--ring`` files; each bad value refused in one line naming the
option, its valid range and the value."""

from __future__ import annotations

import argparse
import math

from vibring_core.design import Design, is_choice
from vibring_core.links import (UnitError, is_integer_parameter, option_flag, parse_number,
                                parse_quantity, quoted)
from vibring_core.ring import DESIGN_INPUTS_REPLACED as RING_REPLACES
from vibring_core.ring import DRIVELINE_INPUTS
from vibring_core.validation import format_range

from app.cli.output import EXIT_BAD_INPUT


class Parser(argparse.ArgumentParser):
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


def number_option(integer: bool = False, valid_range: str = ""):
    return _argument(parse_number, integer, valid_range, "integer" if integer else "number")


def integer_option(low: int, high: int):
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


def spread_option(text: str):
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


def bound_option(text: str):
    """``NAME=LOW:HIGH`` → (name, (low, high))."""
    name, _, rest = text.partition("=")
    parts = rest.split(":")
    if not name or len(parts) != 2:
        raise argparse.ArgumentTypeError(f"must be NAME=LOW:HIGH; got {quoted(text)}")
    try:
        return name.strip(), (parse_number(parts[0]), parse_number(parts[1]))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"bound {exc}") from None


def target_option(text: str):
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


def add_ring(parser) -> None:
    parser.add_argument("--ring", metavar="FILE", default=None,
                        help="evaluate the ring as built given by its parts in this JSON file "
                             "(docs/ring.md) instead of a design's targets")


def add_output(parser, what: str) -> None:
    parser.add_argument("--output", metavar="FILE", default=None,
                        help=f"write {what} here (atomically: written beside it, then "
                        "renamed) instead of stdout")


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


def units_option(text: str):
    """``--units``: a :class:`~vibring_core.units.UnitSystem` by name (any case)."""
    from vibring_core.units import unit_system

    try:
        return unit_system(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
