"""LabVIEW TDMS records (optional: ``pip install 'vibring[loadframe]'`` for ``nptdms``).

The same fields as the CSV contract (:mod:`.records`): the set-up's keys (``test``,
``shunt``, ``resistance_ohm``, ``link_angle_deg``, …) as properties of the file or of the
group, and one group whose channels are named as the CSV columns (``frequency_hz``,
``time_s``, ``force_n``, ``displacement_m``[, ``voltage_v``], or the reduced ones), all of one
length. Problems are said as for a CSV, naming the group or channel.
"""

from __future__ import annotations

import numpy as np

from .records import HEADER_NUMBERS, RAW_COLUMNS, REDUCED_COLUMNS, RecordError, LoadRecord, \
    record_from_table

_KEYS = ("test", "shunt", *HEADER_NUMBERS)


def read_tdms(path, source: str) -> LoadRecord:
    """A :class:`~.records.LoadRecord` from a TDMS file (module docstring)."""
    try:
        from nptdms import TdmsFile
    except ImportError:
        raise RecordError(f"{source}: reading TDMS needs nptdms: pip install "
                          "'vibring[loadframe]' (or export the record as CSV)") from None
    try:
        tdms = TdmsFile.read(path)
    except Exception as exc:  # nptdms raises many kinds for a broken file
        raise RecordError(f"{source}: not a readable TDMS file ({type(exc).__name__}: "
                          f"{str(exc)[:80]})") from None
    groups = [g for g in tdms.groups()
              if {"frequency_hz"} <= {c.name.strip().lower() for c in g.channels()}]
    if not groups:
        raise RecordError(f"{source}: no group has a frequency_hz channel; name the channels "
                          f"{','.join(RAW_COLUMNS)} (or {','.join(REDUCED_COLUMNS)})")
    if len(groups) > 1:
        raise RecordError(f"{source}: groups {groups[0].name!r} and {groups[1].name!r} both "
                          "hold a test; one test per file")
    group = groups[0]
    props = {str(k).lower(): v for k, v in tdms.properties.items()}
    props.update({str(k).lower(): v for k, v in group.properties.items()})
    comments = [f"# {k}: {props[k]}" for k in _KEYS if k in props]
    channels = {c.name.strip().lower(): c for c in group.channels()}
    names = list(channels)
    lengths = {n: len(channels[n]) for n in names}
    if len(set(lengths.values())) > 1:
        short = min(lengths, key=lengths.get)
        raise RecordError(f"{source}: channel {short} has {lengths[short]} samples, the others "
                          f"{max(lengths.values())}; every channel needs one value a row")
    try:
        data = np.column_stack([np.asarray(channels[n][:], dtype=float) for n in names])
    except (TypeError, ValueError):
        raise RecordError(f"{source}: a channel of group {group.name!r} is not numbers") \
            from None
    return record_from_table(source, comments, names, data,
                             line_no=np.arange(data.shape[0]) + 1)
