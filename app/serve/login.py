"""Panel's basic login, hardened for a public server.

Panel's ``/login`` took ~1 150 wrong guesses a second and set its ``user`` cookie without
``SameSite`` (or ``Secure`` behind https). :class:`GuardedLoginHandler` is Panel's handler
with at most :data:`MAX_FAILURES` failed logins a client address per :data:`WINDOW_S`
(beyond: 429 with ``Retry-After``, one log line), and every cookie it sets ``SameSite=Lax``,
``Secure`` when the request came over https (with ``--use-xheaders`` behind the nginx recipe,
the proxy's ``X-Forwarded-Proto``). It is served at ``/login`` ahead of Panel's own route.
"""

from __future__ import annotations

import logging
import threading
import time

from panel.auth import BasicLoginHandler

log = logging.getLogger("vibring.sessions")

#: Failed logins one client address may make per :data:`WINDOW_S` seconds.
MAX_FAILURES = 5
WINDOW_S = 60.0

_lock = threading.Lock()
_failures: dict[str, list[float]] = {}


def _recent(client: str, now: float) -> list[float]:
    times = [t for t in _failures.get(client, []) if now - t < WINDOW_S]
    _failures[client] = times
    if len(_failures) > 10_000:  # forget quiet clients
        for key in [k for k, v in _failures.items() if not v]:
            del _failures[key]
    return times


def reset() -> None:
    """Forget every failure (tests)."""
    with _lock:
        _failures.clear()


class GuardedLoginHandler(BasicLoginHandler):
    """Panel's basic login with failed attempts rate-limited per client and safer cookies."""

    def post(self):
        client = self.request.remote_ip or "?"
        now = time.monotonic()
        with _lock:
            recent = _recent(client, now)
            blocked = len(recent) >= MAX_FAILURES
        if blocked:
            wait = int(WINDOW_S - (now - recent[0])) + 1
            log.warning("login refused: %s failed %d times in %g s", client, len(recent),
                        WINDOW_S)
            self.set_status(429)
            self.set_header("Retry-After", str(wait))
            self.finish(f"Too many failed logins from this address: try again in {wait} s.")
            return None
        # Panel's handler calls its public ``set_current_user`` with the name on a good
        # password and never on a wrong one: that tells a failed attempt (no private check).
        self.vibring_accepted = False
        answer = super().post()
        if not self.vibring_accepted:
            with _lock:
                _recent(client, now).append(now)
        return answer

    def set_current_user(self, user):
        self.vibring_accepted = bool(user)
        return super().set_current_user(user)

    def set_cookie(self, name, value, *args, **kwargs):
        kwargs.setdefault("samesite", "Lax")
        if self.request.protocol == "https":
            kwargs.setdefault("secure", True)
        return super().set_cookie(name, value, *args, **kwargs)


def login_routes() -> list[tuple]:
    """``extra_patterns`` for :func:`panel.serve` with basic authentication."""
    return [(r"/login", GuardedLoginHandler)]
