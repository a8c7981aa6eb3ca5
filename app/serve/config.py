"""What a server is configured with, in one object passed down from :func:`app.serve.server.make_server`
to what needs it (the page route's admission, the websocket's), instead of module globals
rewritten at start."""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass
class ServerConfig:
    """One server's settings (``vibring serve`` options; defaults as shipped).

    Parameters
    ----------
    max_sessions : int
        Open sessions at most (each holds ~5 MB and its share of the server's one thread);
        beyond, a 503 "server busy" page that retries (``--max-sessions``).
    max_builds_per_client : int
        Page builds one client address may start per ``build_window_s`` (a tab reloading a
        few times is fine; a script looping ``GET /`` is not; ``--max-builds-per-client``).
    build_window_s : float
        The window of ``max_builds_per_client`` [s].
    retry_after_s : int
        What a refused page says to wait before it retries [s] (six times that when the
        server is full).
    """

    max_sessions: int = 100
    max_builds_per_client: int = 8
    build_window_s: float = 10.0
    retry_after_s: int = 5

    def __post_init__(self) -> None:
        for name in ("max_sessions", "max_builds_per_client", "retry_after_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be in [1, inf); got {value}")
        window = self.build_window_s
        if isinstance(window, bool) or not isinstance(window, (int, float)) or not (
                0 < window < float("inf")):
            raise ValueError(f"build_window_s must be in (0, inf) s; got {window}")
