"""Load-frame test records: the CSV contract (and LabVIEW TDMS), read and checked.

A record is one test of one set-up. Comment lines ``# key: value`` come first:

- ``# test: ring | cage | blocked`` (the whole ring; stacks removed; stacks replaced by
  rigid blocks);
- for ``ring``: ``# shunt: short | open | resistive | resonant | negative_capacitance`` with
  the circuit's parts ``# resistance_ohm:``, ``# inductance_h:``, ``# negative_capacitance_f:``
  as the circuit has them;
- ``# link_angle_deg:`` and optionally ``# deflection_ratio:`` (carried into the ring for its
  linearisation check; the parts are identified against eq 44's linear cage, as the ring is
  evaluated).

Other ``# key: value`` lines are kept as notes. Then a header row, and either sine dwells as
sampled, ``frequency_hz,time_s,force_n,displacement_m[,voltage_v]`` (rows grouped by
``frequency_hz``, one or many dwells, preload, drift and noise as the rig has them), or
already-reduced data,
``frequency_hz,stiffness_real_n_per_m,stiffness_imag_n_per_m[,stiffness_std_n_per_m]``.

A broken record raises :class:`RecordError` (a ``ValueError``) whose one-line message names
the file, the line or channel, and what to fix; no row is ever dropped silently.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field

import numpy as np

from ..validation import format_range
from .dwell import MIN_CYCLES, MIN_SAMPLES_PER_CYCLE, Dwell, reduce_dwell
from .model import TEST_KINDS, TEST_SHUNTS

#: The largest record read [bytes].
RECORD_MAX_BYTES = 500 * 1024 * 1024
RAW_COLUMNS = ("frequency_hz", "time_s", "force_n", "displacement_m")
RAW_OPTIONAL = ("voltage_v",)
REDUCED_COLUMNS = ("frequency_hz", "stiffness_real_n_per_m", "stiffness_imag_n_per_m")
REDUCED_OPTIONAL = ("stiffness_std_n_per_m",)
#: Header keys and their part: key → (part name, low, high, unit).
HEADER_NUMBERS = {
    "link_angle_deg": ("link_angle", 0.1, 89.9, "deg"),
    "deflection_ratio": ("deflection_ratio", 1e-6, 0.1, "-"),
    "resistance_ohm": ("resistance", 0.0, 1e12, "Ω"),
    "inductance_h": ("inductance", 0.0, 1e6, "H"),
    "negative_capacitance_f": ("negative_capacitance", 0.0, 1.0, "F"),
}
#: The circuit parts each shunt needs in a record's header.
SHUNT_PARTS = {"short": (), "open": (), "resistive": ("resistance_ohm",),
               "resonant": ("resistance_ohm", "inductance_h"),
               "negative_capacitance": ("resistance_ohm", "negative_capacitance_f")}
#: A channel is clipped when this share of its samples sits at its extreme value.
CLIP_SHARE = 0.01


class RecordError(ValueError):
    """A record that cannot be used; the message names the file and what to fix."""


@dataclass(frozen=True)
class LoadRecord:
    """One load-frame test, reduced.

    Attributes
    ----------
    source : str
        The file's name.
    test : {"ring", "cage", "blocked"}
    shunt : str or None
        A ring test's shunt (:data:`~.model.TEST_SHUNTS`).
    link_angle : float
        Unloaded link angle [deg].
    dwells : tuple of Dwell
        In the record's order.
    resistance, inductance, negative_capacitance : float or None
        The shunt's parts [Ω, H, F].
    deflection_ratio : float or None
    scatter_measured : bool
        Each dwell's scatter measured (raw dwells, or a reduced record's std column);
        otherwise the identification estimates it from the fit's residuals.
    raw : bool
        Sampled dwells (else already-reduced rows).
    notes : dict
        Other ``# key: value`` lines.
    """

    source: str
    test: str
    shunt: str | None
    link_angle: float
    dwells: tuple[Dwell, ...]
    resistance: float | None = None
    inductance: float | None = None
    negative_capacitance: float | None = None
    deflection_ratio: float | None = None
    scatter_measured: bool = True
    raw: bool = True
    notes: dict = field(default_factory=dict)

    @property
    def label(self) -> str:
        """``ring, resistive 140 Ω`` and the like."""
        if self.test != "ring":
            return self.test
        r, ind, cn = self.resistance, self.inductance, self.negative_capacitance
        extra = {"resistive": lambda: f" {r:.4g} Ω",
                 "resonant": lambda: f" {r:.4g} Ω, {ind:.4g} H",
                 "negative_capacitance": lambda: f" {r:.4g} Ω, −{cn:.4g} F"}
        part = extra[self.shunt]() if self.shunt in extra else ""
        return f"ring, {self.shunt.replace('_', ' ')}{part}"

    @property
    def frequency_hz(self) -> np.ndarray:
        return np.array([d.frequency_hz for d in self.dwells])

    @property
    def stiffness(self) -> np.ndarray:
        return np.array([d.stiffness for d in self.dwells])

    @property
    def stiffness_std(self) -> np.ndarray:
        return np.array([d.stiffness_std for d in self.dwells])

    def circuit_parts(self) -> dict:
        return {"shunt": self.shunt, "resistance": self.resistance,
                "inductance": self.inductance,
                "negative_capacitance": self.negative_capacitance}


def _fail(source: str, where: str, what: str):
    raise RecordError(f"{source}: {where}{': ' if where else ''}{what}")


def _header(source: str, lines: list[str]) -> tuple[dict, dict, int]:
    """``(values, notes, index of the header row)`` of the leading comment lines."""
    values: dict = {}
    notes: dict = {}
    i = 0
    for i, line in enumerate(lines):
        text = line.strip()
        if not text:
            continue
        if not text.startswith("#"):
            return values, notes, i
        body = text[1:].strip()
        if ":" not in body:
            continue  # a plain comment
        key, value = (s.strip() for s in body.split(":", 1))
        key = key.lower()
        if key in values or key in notes:
            _fail(source, f"line {i + 1}", f"'# {key[:40]}:' is given twice; give it once")
        if key in ("test", "shunt") or key in HEADER_NUMBERS:
            values[key] = value
        else:
            notes[key[:80]] = value[:200]
    _fail(source, "", "no header row after the comment lines (expected "
          f"{','.join(RAW_COLUMNS)} or {','.join(REDUCED_COLUMNS)})")


def _setup(source: str, values: dict) -> dict:
    """The set-up of the header's values: test, shunt, parts, all checked."""
    test = values.get("test")
    if test is None:
        _fail(source, "header", f"no '# test:' line; give '# test: {' | '.join(TEST_KINDS)}'")
    if test not in TEST_KINDS:
        _fail(source, "header", f"'# test: {test[:40]}' is not a set-up; give one of "
              f"{', '.join(TEST_KINDS)}")
    out: dict = {"test": test, "shunt": None}
    for key, (name, low, high, unit) in HEADER_NUMBERS.items():
        if key not in values:
            continue
        try:
            number = float(values[key])
        except ValueError:
            number = math.nan
        inclusive = (key not in ("inductance_h", "negative_capacitance_f"), True)
        ok = math.isfinite(number) and (number >= low if inclusive[0] else number > low) \
            and number <= high
        if not ok:
            _fail(source, "header", f"'# {key}: {values[key][:40]}' must be a number in "
                  f"{format_range(low, high, inclusive)} {unit}")
        out[name] = number
    if "link_angle" not in out:
        _fail(source, "header", "no '# link_angle_deg:' line; give the unloaded link angle "
              "in degrees, in [0.1, 89.9]")
    shunt = values.get("shunt")
    if test == "ring":
        if shunt is None:
            _fail(source, "header", "a ring test needs '# shunt: "
                  f"{' | '.join(TEST_SHUNTS)}'")
        if shunt not in TEST_SHUNTS:
            _fail(source, "header", f"'# shunt: {shunt[:40]}' is not a shunt; give one of "
                  f"{', '.join(TEST_SHUNTS)}")
        out["shunt"] = shunt
        for key in SHUNT_PARTS[shunt]:
            if key not in values:
                _fail(source, "header", f"the {shunt.replace('_', ' ')} shunt needs "
                      f"'# {key}:' (its part value)")
    elif shunt is not None:
        _fail(source, "header", f"'# shunt:' is for ring tests; a {test} test has no "
              "stacks to shunt (leave it out)")
    given = {k for k in ("resistance_ohm", "inductance_h", "negative_capacitance_f")
             if k in values}
    extra = sorted(given - set(SHUNT_PARTS.get(shunt, ()) if shunt else ()))
    if extra:
        what = f"the {shunt.replace('_', ' ')} shunt" if shunt else f"a {test} test"
        _fail(source, "header", f"'# {extra[0]}:' is not a part of {what} (leave it out)")
    return out


def _columns(source: str, line_no: int, header: str) -> tuple[list[str], bool]:
    names = [c.strip().lower() for c in header.split(",")]
    raw = "time_s" in names
    need, optional = (RAW_COLUMNS, RAW_OPTIONAL) if raw else (REDUCED_COLUMNS,
                                                              REDUCED_OPTIONAL)
    missing = [c for c in need if c not in names]
    if missing and not raw and any(c in names for c in ("force_n", "displacement_m")):
        need, optional, raw = RAW_COLUMNS, RAW_OPTIONAL, True
        missing = [c for c in need if c not in names]
    if missing:
        _fail(source, f"line {line_no}", f"missing column {missing[0]}; the header must name "
              f"{','.join(need)}[,{','.join(optional)}]")
    unknown = [c for c in names if c not in need + optional]
    if unknown:
        _fail(source, f"line {line_no}", f"unknown column {unknown[0][:40]!r}; the columns are "
              f"{','.join(need + optional)}")
    twice = [c for c in names if names.count(c) > 1]
    if twice:
        _fail(source, f"line {line_no}", f"column {twice[0]} is named twice")
    return names, raw


def _numbers(source: str, lines: list[str], first: int, width: int) -> tuple[np.ndarray,
                                                                             np.ndarray]:
    """The data rows as floats and each row's line number; a bad row is named."""
    body = lines[first:]
    kept = [i for i, line in enumerate(body) if line.strip()]
    text = "\n".join(body[i] for i in kept)
    if not kept:
        _fail(source, "", "no data rows after the header")
    try:
        data = np.loadtxt(io.StringIO(text), delimiter=",", ndmin=2, comments=None)
        if data.shape[1] != width:
            raise ValueError
    except ValueError:
        for j, i in enumerate(kept):
            cells = body[i].split(",")
            if len(cells) != width:
                _fail(source, f"line {first + i + 1}", f"{len(cells)} values where the header "
                      f"names {width}")
            for c, cell in enumerate(cells):
                try:
                    float(cell)
                except ValueError:
                    _fail(source, f"line {first + i + 1}", f"{cell.strip()[:30]!r} in column "
                          f"{c + 1} is not a number")
        raise
    line_no = np.asarray(kept) + first + 1
    bad = ~np.isfinite(data)
    if bad.any():
        row = int(np.argwhere(bad)[0][0])
        _fail(source, f"line {line_no[row]}", "a value is NaN or infinite; every value must be "
              "a finite number")
    return data, line_no


def _clipped(values: np.ndarray) -> float | None:
    """The extreme value a channel is clipped at, else ``None`` (module's CLIP_SHARE, and a
    run of three samples there)."""
    for extreme in (values.max(), values.min()):
        at = values == extreme
        if at.sum() >= max(3, CLIP_SHARE * values.size):
            run = at[:-2] & at[1:-1] & at[2:]
            if run.any():
                return float(extreme)
    return None


def _dwells_raw(source: str, names: list[str], data: np.ndarray, line_no: np.ndarray
                ) -> tuple[Dwell, ...]:
    col = {n: data[:, names.index(n)] for n in names}
    freq = col["frequency_hz"]
    if np.any(freq <= 0.0):
        row = int(np.argmax(freq <= 0.0))
        _fail(source, f"line {line_no[row]}", f"frequency_hz {freq[row]:g} must be positive")
    starts = np.flatnonzero(np.r_[True, freq[1:] != freq[:-1]])
    ends = np.r_[starts[1:], freq.size]
    seen: dict = {}
    out = []
    for s, e in zip(starts, ends):
        f = float(freq[s])
        where = f"the dwell at {f:g} Hz (lines {line_no[s]}-{line_no[e - 1]})"
        if f in seen:
            _fail(source, f"line {line_no[s]}", f"rows of {f:g} Hz appear again after line "
                  f"{seen[f]}; keep each dwell's rows together")
        seen[f] = int(line_no[e - 1])
        t = col["time_s"][s:e]
        back = np.flatnonzero(np.diff(t) <= 0.0)
        if back.size:
            i = s + int(back[0]) + 1
            _fail(source, f"line {line_no[i]}", f"time goes backwards or repeats "
                  f"({col['time_s'][i]:g} s after {col['time_s'][i - 1]:g} s); time must "
                  "increase within a dwell")
        n = e - s
        rate = (n - 1) / float(t[-1] - t[0]) if n > 1 else 0.0
        cycles = n * f / rate if n > 1 else 0.0  # each sample stands for 1/rate
        if cycles < MIN_CYCLES:
            _fail(source, where, f"holds {cycles:.2g} cycles; a dwell needs at least "
                  f"{MIN_CYCLES:g} (record it longer)")
        if rate < MIN_SAMPLES_PER_CYCLE * f:
            _fail(source, where, f"is sampled at {rate:.4g} Hz, under {MIN_SAMPLES_PER_CYCLE:g}"
                  f"× its drive frequency; sample faster")
        for name in names[1:]:
            if name == "time_s":
                continue
            clip = _clipped(col[name][s:e])
            if clip is not None:
                _fail(source, f"channel {name}", f"clipped at {clip:g} in {where}; record it "
                      "again with a larger input range")
        if np.ptp(col["displacement_m"][s:e]) == 0.0 or np.ptp(col["force_n"][s:e]) == 0.0:
            _fail(source, where, "a channel is constant; check the probe and the load cell")
        out.append(reduce_dwell(t, f, col["force_n"][s:e], col["displacement_m"][s:e],
                                col["voltage_v"][s:e] if "voltage_v" in col else None,
                                lines=(int(line_no[s]), int(line_no[e - 1]))))
    return tuple(out)


def _dwells_reduced(source: str, names: list[str], data: np.ndarray, line_no: np.ndarray
                    ) -> tuple[tuple[Dwell, ...], bool]:
    col = {n: data[:, names.index(n)] for n in names}
    freq = col["frequency_hz"]
    for name, ok, what in (("frequency_hz", freq > 0.0, "must be positive"),
                           ("stiffness_std_n_per_m",
                            col.get("stiffness_std_n_per_m", np.ones_like(freq)) > 0.0,
                            "must be positive")):
        if not ok.all():
            row = int(np.argmin(ok))
            _fail(source, f"line {line_no[row]}", f"{name} {col[name][row]:g} {what}")
    k = col["stiffness_real_n_per_m"] + 1j * col["stiffness_imag_n_per_m"]
    measured = "stiffness_std_n_per_m" in col
    std = col["stiffness_std_n_per_m"] if measured else np.abs(k)  # relative, scaled later
    return tuple(Dwell(frequency_hz=float(f), stiffness=complex(kk), stiffness_std=float(s),
                       lines=(int(n), int(n)))
                 for f, kk, s, n in zip(freq, k, std, line_no)), measured


def _record(source: str, setup: dict, notes: dict, names: list[str], raw: bool,
            data: np.ndarray, line_no: np.ndarray) -> LoadRecord:
    """The checked table's dwells (sampled, or reduced rows) as a :class:`LoadRecord`: the
    one tail of a CSV's, a TDMS file's and a synthetic record's reading."""
    if raw:
        dwells, measured = _dwells_raw(source, names, data, line_no), True
    else:
        dwells, measured = _dwells_reduced(source, names, data, line_no)
    return LoadRecord(source=source, dwells=dwells, scatter_measured=measured, raw=raw,
                      notes=notes, **setup)


def parse_record(source: str, text: str) -> LoadRecord:
    """A :class:`LoadRecord` from a record's text (the CSV contract, module docstring)."""
    lines = text.splitlines()
    values, notes, head = _header(source, lines)
    setup = _setup(source, values)
    names, raw = _columns(source, head + 1, lines[head])
    data, line_no = _numbers(source, lines, head + 1, len(names))
    return _record(source, setup, notes, names, raw, data, line_no)


def record_from_table(source: str, comments: list[str], names: list[str], data: np.ndarray,
                      line_no: np.ndarray | None = None) -> LoadRecord:
    """A record from its comment lines, column names and data rows (a TDMS file's channels,
    a synthetic record): the same checks and reduction as a CSV's."""
    values, notes, _ = _header(source, [*comments, ",".join(names)])
    setup = _setup(source, values)
    names, raw = _columns(source, len(comments) + 1, ",".join(names))
    data = np.asarray(data, dtype=float)
    if line_no is None:
        line_no = np.arange(data.shape[0]) + len(comments) + 2
    if not np.isfinite(data).all():
        row = int(np.argwhere(~np.isfinite(data))[0][0])
        _fail(source, f"row {line_no[row]}", "a value is NaN or infinite; every value must be "
              "a finite number")
    return _record(source, setup, notes, names, raw, data, line_no)


def check_record_size(source: str, size: int) -> None:
    """``RecordError`` if a file of ``size`` [bytes] is over :data:`RECORD_MAX_BYTES`."""
    if size > RECORD_MAX_BYTES:
        _fail(source, "", f"{size / 1e6:.0f} MB, over the {RECORD_MAX_BYTES / 1e6:.0f} MB a "
              "record may hold; split the campaign into one file per test")


def parse_bytes(source: str, raw: bytes) -> LoadRecord:
    """A record from a file's bytes (an upload's, say); size bounded by the caller."""
    if len(raw) > RECORD_MAX_BYTES:
        _fail(source, "", f"over the {RECORD_MAX_BYTES / 1e6:.0f} MB a record may hold")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        _fail(source, f"byte {exc.start}", "not UTF-8 text; save the record as CSV text")
    if "\x00" in text:
        _fail(source, "", "holds NUL bytes: not a CSV text record")
    return parse_record(source, text)


def check_campaign(records: list[LoadRecord]) -> None:
    """``RecordError`` unless the records are one ring's: at least one, one link angle."""
    if not records:
        raise RecordError("no test records given")
    angles = {r.link_angle for r in records}
    if len(angles) > 1:
        first = records[0]
        other = next(r for r in records if r.link_angle != first.link_angle)
        raise RecordError(f"{other.source}: header: link_angle_deg {other.link_angle:g} differs "
                          f"from {first.source}'s {first.link_angle:g}; a campaign is one "
                          "ring (one link angle)")
