"""Named designs: several designs kept side by side in a session, saved to and read from a JSON
file. A file is untrusted input: its size, shape, names and every value are checked, and what
cannot be used is reported, never half-loaded.
"""

from __future__ import annotations

import json

from vibring_core.design import Design
from vibring_core.ring import Ring

#: At most this many named designs in a session (each is a trace on every plot).
MAX_NAMED = 5
MAX_NAME_CHARS = 40
#: Largest named-designs file read [bytes].
MAX_FILE_BYTES = 100_000
FORMAT = "vibring-named-designs"
VERSION = 1


def clean_name(name: str) -> str:
    """A design name as kept: stripped, one line, 1 to :data:`MAX_NAME_CHARS` characters.

    Raises
    ------
    ValueError
        ``"name must be 1 to 40 characters; got ''"``.
    """
    text = " ".join(str(name).split())
    if not 0 < len(text) <= MAX_NAME_CHARS:
        shown = text if len(text) <= MAX_NAME_CHARS else text[:MAX_NAME_CHARS] + "…"
        raise ValueError(f"name must be 1 to {MAX_NAME_CHARS} characters; got {shown!r}")
    return text


def to_json(named: dict) -> str:
    """The named designs as JSON text: ``{"format", "version", "designs": [{"name",
    "inputs"}]}`` (SI units); a ring as built (a calibrated prototype, say) as ``{"name",
    "ring"}`` with its parts."""
    def entry(name, kept):
        if isinstance(kept, Ring):
            return {"name": name, "ring": kept.to_dict()}
        return {"name": name, "inputs": kept.inputs()}

    return json.dumps({"format": FORMAT, "version": VERSION,
                       "designs": [entry(name, kept) for name, kept in named.items()]},
                      indent=1, ensure_ascii=False, allow_nan=False)


def from_json(data: bytes | str, design_class: type[Design] = Design
              ) -> tuple[dict[str, Design], list[str]]:
    """Named designs from a file's bytes: ``(designs, problems)``.

    Every design is validated as the explorer validates a typed value; a design with a bad
    name or value is skipped and named in ``problems``. A file that is too large, not JSON or
    not in this format raises ``ValueError``.
    """
    if len(data) > MAX_FILE_BYTES:
        raise ValueError(f"a named-designs file must be at most {MAX_FILE_BYTES} bytes; got "
                         f"{len(data)}")
    try:
        doc = json.loads(data)
    except (ValueError, UnicodeDecodeError):
        raise ValueError("the file is not JSON (expected a vibring named-designs file)") from None
    except RecursionError:  # ~5 kB of nested brackets is enough for the JSON parser
        raise ValueError("the file nests too deeply to be a vibring named-designs file"
                         ) from None
    if not (isinstance(doc, dict) and doc.get("format") == FORMAT
            and isinstance(doc.get("designs"), list)):
        raise ValueError(f"the file is not a vibring named-designs file (format {FORMAT!r})")
    known = design_class.input_parameters()
    out: dict[str, Design] = {}
    problems: list[str] = []
    for i, entry in enumerate(doc["designs"]):
        label = f"design {i + 1}"
        try:
            if isinstance(entry, dict) and isinstance(entry.get("ring"), dict):
                name = clean_name(entry.get("name", ""))
                label = repr(name)
                if len(out) >= MAX_NAMED:
                    problems.append(f"{label} skipped: at most {MAX_NAMED} named designs")
                    continue
                out[name] = Ring.from_dict(entry["ring"])
                continue
            if not isinstance(entry, dict) or not isinstance(entry.get("inputs"), dict):
                raise ValueError("it has no inputs (nor a ring's parts)")
            name = clean_name(entry.get("name", ""))
            label = repr(name)
            unknown = sorted(set(entry["inputs"]) - set(known))
            if unknown:
                raise ValueError(f"unknown inputs {', '.join(map(repr, unknown[:5]))}")
            inputs = dict(entry["inputs"])
            stale = design_class.unused_circuit_values(inputs)
            for value_name in stale:  # an older file kept another circuit's values
                inputs[value_name] = None
            design = design_class(**inputs)
            design.validate()
        except (ValueError, TypeError) as exc:
            problems.append(f"{label} skipped: {exc}")
            continue
        except Exception as exc:  # a hostile value: said, the rest of the file still read
            problems.append(f"{label} skipped: its values cannot be used "
                            f"({type(exc).__name__})")
            continue
        if len(out) >= MAX_NAMED:
            problems.append(f"{label} skipped: at most {MAX_NAMED} named designs")
            continue
        if stale:  # said only for a design that is kept
            problems.append(f"{label}: {', '.join(stale)} dropped (its circuit and tuning do "
                            f"not use {'them' if len(stale) > 1 else 'it'})")
        out[name] = design
    return out, problems
