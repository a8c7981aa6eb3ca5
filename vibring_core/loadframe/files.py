"""A record file read from disk: CSV (:mod:`.records`) or LabVIEW TDMS (:mod:`.tdms`), and a
campaign of them. Apart from both readers, so that neither imports the other."""

from __future__ import annotations

import os

from .records import LoadRecord, RecordError, check_campaign, check_record_size, parse_bytes
from .tdms import read_tdms


def read_record(path) -> LoadRecord:
    """Read one record file: CSV (the contract), or ``.tdms`` with ``nptdms`` installed.

    Raises
    ------
    RecordError
        The file is missing, larger than :data:`.records.RECORD_MAX_BYTES`, not text, or
        breaks the contract; the message names the file, the line or channel and what to fix.
    """
    source = os.path.basename(str(path))
    try:
        size = os.path.getsize(path)
    except OSError as exc:
        raise RecordError(f"{source}: cannot read it ({exc.strerror})") from None
    check_record_size(source, size)
    if str(path).lower().endswith(".tdms"):
        return read_tdms(path, source)
    with open(path, "rb") as fh:
        raw = fh.read()
    return parse_bytes(source, raw)


def read_records(paths) -> list[LoadRecord]:
    """Read every record of a campaign (:func:`read_record`), checking they describe one
    ring (the same link angle)."""
    read = [read_record(p) for p in paths]
    check_campaign(read)
    return read
