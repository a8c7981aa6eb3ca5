"""The guard every workaround of :mod:`app.patches` stands behind: the versions it was tested
on, and the workarounds a check turned off when the server started."""

from __future__ import annotations

import functools
import logging

import bokeh
import panel as pn

log = logging.getLogger("vibring.internals")

#: Versions each workaround was written and tested for: (lowest, first excluded) of
#: ``major.minor``.
TESTED = {"panel": ((1, 9), (1, 10)), "bokeh": ((3, 9), (3, 10))}


class InternalChanged(RuntimeError):
    """A private API a workaround relies on is not what it was tested against."""


def parse_version(text: str) -> tuple[int, int]:
    major, minor = text.split(".")[:2]
    return int(major), int("".join(ch for ch in minor if ch.isdigit()) or 0)


def tested(package: str) -> bool:
    """Whether the installed ``package`` (panel or bokeh) is a version the workarounds were
    tested on."""
    return _in_range(package, pn.__version__ if package == "panel" else bokeh.__version__)


@functools.lru_cache(maxsize=None)
def _in_range(package: str, version: str) -> bool:
    # Cached: LiveHTML asks on every slider move.
    low, high = TESTED[package]
    return low <= parse_version(version) < high


_warned: set[str] = set()


def reset_warnings() -> None:
    """Forget which skipped workarounds were already logged (each is logged once)."""
    _warned.clear()


#: Workarounds a failing check turned off when the server started (:func:`check_at_start`):
#: name → why.
turned_off: dict[str, str] = {}


def enabled(package: str, what: str) -> bool:
    """Whether the workaround ``what`` of ``package`` (panel or bokeh) applies here: its
    library is a tested version and no check turned it off at start (else ``False``, said
    once in the log)."""
    if what in turned_off:  # (said once, when the server started)
        return False
    if tested(package):
        return True
    if what not in _warned:
        _warned.add(what)
        log.warning("%s skipped: %s %s is outside the tested range %s", what, package,
                    pn.__version__ if package == "panel" else bokeh.__version__,
                    TESTED[package])
    return False




def check_at_start(checks: dict) -> dict[str, str]:
    """Check every workaround's internal (``checks``: name → (library, check)) when the
    server starts (~50 ms), before any is installed: one that is not as tested, or whose
    library is outside the tested range, is turned off with one logged line (the explorer
    works without it, only slower). Returns the workarounds turned off, name → why."""
    for what, (package, check) in checks.items():
        if what in turned_off:
            continue
        if not tested(package):
            version = pn.__version__ if package == "panel" else bokeh.__version__
            why = f"{package} {version} is outside the tested range {TESTED[package]}"
        else:
            try:
                check()
                continue
            except Exception as error:  # InternalChanged, or the internal is gone altogether
                why = f"{type(error).__name__}: {error}"
        turned_off[what] = why
        _warned.add(what)  # (this line says it: not again at its first use)
        log.warning("workaround %r turned off at start: %s", what, why)
    return dict(turned_off)
