"""A design as text: link (URL query) keys and values, and the plain-number syntax shared by
links and the command line. Everything here derives from the parameters of
:class:`vibring_core.Design` (their :class:`~vibring_core.design.Spec`); nothing imports
Panel.
"""

from __future__ import annotations

import re
import urllib.parse

import param

from vibring_core.design import Design, is_choice

#: Plain ASCII numbers only (no ``1_000``, no Arabic-Indic digits, no ``0x10``), as links and
#: the command line accept them; ``nan``/``inf`` are read so that the design can refuse them
#: with its range message.
_FLOAT = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?:inf|infinity|nan)",
                    re.IGNORECASE | re.ASCII)
_INTEGER = re.compile(r"[+-]?\d+", re.ASCII)

#: A received text is quoted in a message up to this many characters.
QUOTE_CHARS = 40


def quoted(text: str) -> str:
    """``repr(text)``, cut to :data:`QUOTE_CHARS` characters (a message never echoes a
    100 kB value whole)."""
    if len(text) <= QUOTE_CHARS:
        return repr(text)
    return repr(text[:QUOTE_CHARS]) + f"… ({len(text)} characters)"


def link_text(raw) -> str:
    """A URL query argument's text: ``str`` or ``bytes`` (UTF-8, undecodable bytes replaced),
    or a list of them, the last one counting."""
    raw = raw[-1] if isinstance(raw, (list, tuple)) else raw
    return raw.decode("utf-8", "replace") if isinstance(raw, bytes) else str(raw)


def is_integer_parameter(parameter: param.Parameter) -> bool:
    return isinstance(parameter, param.Integer)


def parse_number(text: str, integer: bool = False) -> int | float:
    """A plain ASCII number, e.g. ``0.7``, ``-3``, ``1e-6`` (``int`` if ``integer``).

    Raises
    ------
    ValueError
        ``"must be a number; got '0,8'"`` (or ``an integer``), the text quoted and cut.
    """
    text = text.strip()
    if integer:
        if _INTEGER.fullmatch(text):
            return int(text)
        raise ValueError(f"must be an integer; got {quoted(text)}")
    if _FLOAT.fullmatch(text):
        return float(text)
    raise ValueError(f"must be a number; got {quoted(text)}")


class UnitError(ValueError):
    """A number given with a unit its input does not take (the message names the units)."""


def parameter_units(parameter: param.Parameter) -> dict[str, float]:
    """The units a design input's value may be written in → each one's size in SI: its SI
    unit and its display unit (``"F": 1.0, "µF": 1e-6``); none for a dimensionless input."""
    spec = parameter.spec
    units = {}
    if spec.unit not in ("-", ""):
        units[spec.unit] = 1.0
    if spec.display_unit not in ("-", "", spec.unit):
        units[spec.display_unit] = spec.display_factor
    return units


_WITH_UNIT = re.compile(r"(?P<number>[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*"
                        r"(?P<unit>[A-Za-zµ°%][A-Za-z0-9µ°%/]*)")


def parse_quantity(text: str, parameter: param.Parameter, integer: bool = False):
    """A number with an optional unit of its input (:func:`parameter_units`): ``1.6e-6``
    (SI), ``1.6e-6F``, ``1.6µF`` or ``1.6 uF`` (``u`` for ``µ``), ``49N/µm``. Returns the SI
    value (``int`` if ``integer``).

    Raises
    ------
    UnitError
        A unit the input does not take: ``"unit must be F or µF (u for µ); got 'mF'"``.
    ValueError
        Not a number (:func:`parse_number`).
    """
    units = parameter_units(parameter)
    try:
        return parse_number(text, integer)
    except ValueError:
        match = _WITH_UNIT.fullmatch(text.strip())
        # A dimensionless input takes a plain number; "0x1" is not 0 in a unit "x1".
        if match is None or not units or any(c.isdigit() for c in match.group("unit")):
            raise
    written = match.group("unit")
    unit = re.sub(r"(^|/)u", r"\1µ", written)
    if unit not in units:
        known = " or ".join(units)
        raise UnitError(f"unit must be {known}{' (u for µ)' if 'µ' in known else ''}; got "
                        f"{quoted(written)}")
    value = parse_number(match.group("number"), integer and units[unit] == 1.0)
    si = value * units[unit]
    if integer:
        return int(round(si))
    return float(f"{si:.15g}")  # 1.6 µF is 1.6e-06 F, not 1.6000000000000001e-06


def option_flag(name: str, parameter: param.Parameter) -> str:
    """The command-line option of a design input: its link key, dashed (``--link-angle``)."""
    return "--" + (parameter.spec.key or name).replace("_", "-")


def link_keys(design_class: type[Design] = Design) -> dict[str, str]:
    """Link key → parameter name, for every design input."""
    return {(p.spec.key or name): name for name, p in design_class.input_parameters().items()}


def parse_query(args: dict, design_class: type[Design] = Design) -> tuple[dict, dict]:
    """Design values from URL query arguments (``str`` or ``bytes``, or lists of them, the
    last one counting); returns ``(values, errors)`` keyed by parameter name."""
    values, errors = {}, {}
    parameters = design_class.input_parameters()
    for key, name in link_keys(design_class).items():
        if key not in args:
            continue
        text = link_text(args[key])
        if parameters[name].allow_None and text.strip() == "":
            values[name] = None
            continue
        if is_choice(parameters[name]):  # a name: the design accepts it or says why not
            values[name] = text.strip()
            continue
        try:
            values[name] = parse_number(text, is_integer_parameter(parameters[name]))
        except ValueError as exc:
            errors[name] = f"Link value {key}: {exc}; kept the default."
    return values, errors


def design_query(design: Design) -> dict:
    """A design as link values (link key → value): every input a link always carries, and
    the others where they differ from their defaults."""
    out = {}
    values = design.inputs()
    for name, p in type(design).input_parameters().items():
        value = values[name]
        if p.spec.always_in_link or (value is not None and value != p.default):
            out[p.spec.key or name] = value
    return out


def query_text(value) -> str:
    """A link value as short text: ``45`` for 45.0, ``0.75``, ``1e-06``."""
    if isinstance(value, str):
        return value
    if isinstance(value, float) and value.is_integer() and 1 <= abs(value) < 1e15:
        return str(int(value))
    return repr(value)


def design_url(base: str, design: Design) -> str:
    """The explorer URL whose query string reproduces ``design``."""
    query = {k: query_text(v) for k, v in design_query(design).items()}
    return f"{base}/?{urllib.parse.urlencode(query)}"


def parse_peak_ft(text: str | None, name: str) -> float | None:
    """An optional peak-FT level [dB] typed by a user (``name``: "peak-FT target", ...):
    ``None`` when empty.

    Raises
    ------
    ValueError
        Not a plain number, or outside [-200, 200] dB (named, with the text received).
    """
    import math

    text = (text or "").strip()
    if not text:
        return None
    try:
        value = parse_number(text)
    except ValueError as exc:
        raise ValueError(f"{name} {exc}") from None
    if not math.isfinite(value) or not -200.0 <= value <= 200.0:
        raise ValueError(f"{name} must be in [-200, 200] dB; got {quoted(text)}")
    return value


#: Link keys of a ring given by its parts: ``ring_`` and the part's name (``ring_k_sc``).
RING_PREFIX = "ring_"


def ring_query(ring) -> dict:
    """A ring as built as link values (``ring_<part>`` → value; SI), the parts it has."""
    return {RING_PREFIX + name: value for name, value in ring.to_dict().items()}


def parse_ring_query(args: dict):
    """The ring of a link's ``ring_*`` keys: ``(Ring, None)``, ``(None, None)`` without any,
    or ``(None, message)`` for a ring the keys do not make (the message names the part)."""
    from vibring_core.ring import Ring

    parts = {}
    for key, raw in args.items():
        if not (isinstance(key, str) and key.startswith(RING_PREFIX)):
            continue
        text = link_text(raw).strip()
        name = key[len(RING_PREFIX):]
        if name == "shunt":
            parts[name] = text
            continue
        try:
            parts[name] = parse_number(text)
        except ValueError as exc:
            return None, f"Link value {quoted(key[:40])}: {exc}; the design is shown instead."
    if not parts:
        return None, None
    try:
        return Ring.from_dict(parts), None
    except ValueError as exc:
        return None, f"Link's ring: {exc}; the design is shown instead."
