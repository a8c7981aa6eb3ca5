"""What the ``vibring`` commands give back: their output written atomically (or to stdout),
JSON without NaN, netCDF, the exit codes, and the errors a command reports in one line."""

from __future__ import annotations

import os
import sys
import tempfile

from vibring_core.links import quoted

#: Exit status of ``vibring check`` when any check fails.
EXIT_CHECK_FAILED = 1
#: Bad input or an output that cannot be written (one line on stderr).
EXIT_BAD_INPUT = 2
#: An unexpected internal error (one line, no traceback).
EXIT_INTERNAL = 3


class MissingDependency(RuntimeError):
    """An optional dependency of one command is not installed."""


class Terminated(BaseException):
    """SIGTERM or SIGHUP during a command: raised where the command is, so that a file being
    written is removed (:func:`write_atomically`) before the program exits 128 + the signal."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def terminate_cleanly() -> None:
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
    write_atomically(output, lambda path: _write_text(path, write))


def _write_text(path: str, write) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
    with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
        write(fh)
        fh.flush()
        if os.path.isfile(path):
            os.fsync(fh.fileno())


def write_atomically(output: str, write_path) -> None:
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


def to_json(data) -> str:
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


def write_netcdf(dataset, path: str) -> None:
    try:
        dataset.to_netcdf(path)
    except (ImportError, ValueError) as exc:  # no netCDF engine (netCDF4, h5netcdf, scipy)
        raise MissingDependency(f"writing .nc needs a netCDF engine: pip install netCDF4 "
                                f"or scipy ({exc})") from None
