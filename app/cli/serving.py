"""``vibring serve``: its security options checked before anything starts, and the C
allocator the server runs on."""

from __future__ import annotations

import os
import sys


def max_num_procs() -> int:
    """Most ``vibring serve --num-procs``: two per core (each process holds ~150 MB)."""
    return 2 * (os.cpu_count() or 1)


def cmd_serve(args) -> int:
    from app.serve.server import serve  # Panel is imported only here

    origins = args.allow_websocket_origin
    if not origins and os.environ.get("VIBRING_ALLOWED_ORIGIN"):
        origins = [o.strip() for o in os.environ["VIBRING_ALLOWED_ORIGIN"].split(",")
                   if o.strip()]
    serve(port=args.port, address=args.address, allow_websocket_origin=origins,
          num_procs=args.num_procs, max_sessions=args.max_sessions,
          max_builds_per_client=args.max_builds_per_client,
          **({"use_xheaders": True} if args.use_xheaders else {}), **public_options(args))
    return 0


def public_options(args) -> dict:
    """``vibring serve``'s session-signing and authentication options as server options,
    checked first: a signed server needs ``$BOKEH_SECRET_KEY``, a login needs a cookie
    secret."""
    options: dict = {}
    if args.session_ids == "signed":
        key = os.environ.get("BOKEH_SECRET_KEY", "")
        if len(key) < 32:
            raise ValueError("--session-ids signed needs BOKEH_SECRET_KEY set to a secret of "
                             "at least 32 characters (bokeh secret makes one); got "
                             f"{len(key)} characters")
        options.update(sign_sessions=True, secret_key=key, generate_session_ids=True)
    for flag, value, instead in (("--cookie-secret", args.cookie_secret,
                                  "$BOKEH_COOKIE_SECRET or --cookie-secret-file"),
                                 ("--basic-auth", args.basic_auth if args.basic_auth and
                                  not os.path.isfile(args.basic_auth) else None,
                                  "$VIBRING_BASIC_AUTH or a JSON file of user → password"),
                                 ("--oauth-secret", args.oauth_secret,
                                  "$PANEL_OAUTH_SECRET")):
        if value:
            print(f"vibring: warning: {flag} on the command line can be read by every user "
                  f"of this machine (/proc/PID/cmdline); use {instead}", file=sys.stderr)
    cookie_secret = (args.cookie_secret or _secret_file(args.cookie_secret_file,
                                                        "--cookie-secret-file")
                     or os.environ.get("BOKEH_COOKIE_SECRET"))
    basic_auth = args.basic_auth or os.environ.get("VIBRING_BASIC_AUTH")
    oauth_secret = args.oauth_secret or os.environ.get("PANEL_OAUTH_SECRET")
    if basic_auth or args.oauth_provider:
        if not cookie_secret:
            raise ValueError("--basic-auth and --oauth-provider need --cookie-secret (or "
                             "BOKEH_COOKIE_SECRET)")
        options["cookie_secret"] = cookie_secret
    if basic_auth:
        options["basic_auth"] = basic_auth
    if args.oauth_provider:
        if not (args.oauth_key and oauth_secret):
            raise ValueError("--oauth-provider needs --oauth-key and --oauth-secret (or "
                             "PANEL_OAUTH_SECRET)")
        options.update(oauth_provider=args.oauth_provider, oauth_key=args.oauth_key,
                       oauth_secret=oauth_secret)
    return options


def _secret_file(path: str | None, flag: str) -> str | None:
    """The secret in the file at ``path`` (its first line), or ``None`` without a path."""
    if path is None:
        return None
    try:
        with open(path, encoding="utf-8") as fh:
            secret = fh.readline().strip()
    except OSError as exc:
        raise ValueError(f"{flag} {path}: cannot be read ({exc.strerror})") from None
    if not secret:
        raise ValueError(f"{flag} {path}: the file holds no secret on its first line")
    return secret


#: ``vibring serve`` runs on a C allocator that hands freed memory back. On Python's own
#: (pymalloc) a closed session's memory stays in partly used arenas: 30 sessions opened and
#: closed left the server at 176 MB from 106 MB 45 s later. On glibc's ``malloc`` (trimmed
#: after each collection) it was 96 MB, but freeing a closed session took 2.5 times as long
#: (a collection of five: 645 ms against 260 ms) and joins ~10 % longer; on jemalloc (Debian's
#: ``libjemalloc2``) with a purging thread, 112 MB (and 141 MB with everyone, against 226),
#: 304 ms, and joins as fast as pymalloc. So: jemalloc where it is installed, else glibc's.
#: Set ``PYTHONMALLOC`` yourself to choose another (nothing here is changed then).


SERVER_ALLOCATOR = "malloc"


#: jemalloc's settings: a purging thread, dirty pages handed back after ~1 s, and no dedicated
#: arena for allocations over 8 MiB (``oversize_threshold:0``). That arena keeps none of its
#: freed pages, so each of a tolerance run's large arrays was faulted in afresh: the run took
#: 0.41 s on it against 0.34 s on pymalloc and 0.25 s without it, and 3 s after the work the
#: process held 84 → 86 MB (``benchmarks/allocator.py``; issue 28 #15's gap).
JEMALLOC_CONF = ("background_thread:true,dirty_decay_ms:1000,muzzy_decay_ms:0,"
                 "oversize_threshold:0")


def server_environment(environ: dict, jemalloc: str | None) -> dict | None:
    """The environment ``vibring serve`` runs in (``None``: as it is): ``PYTHONMALLOC`` set
    to :data:`SERVER_ALLOCATOR`, and ``jemalloc`` (a library name or path, if installed)
    preloaded with :data:`JEMALLOC_CONF` unless the environment sets its own."""
    if environ.get("PYTHONMALLOC"):
        return None
    env = {**environ, "PYTHONMALLOC": SERVER_ALLOCATOR}
    preload = environ.get("LD_PRELOAD", "")
    if jemalloc and "jemalloc" not in preload:
        env["LD_PRELOAD"] = f"{preload} {jemalloc}".strip()
        env.setdefault("MALLOC_CONF", JEMALLOC_CONF)
    return env


def serve_on_system_allocator() -> None:
    """Run this same command again (the same process) in :func:`server_environment`: the
    allocator is chosen only when a program starts."""
    import ctypes.util

    env = server_environment(dict(os.environ), ctypes.util.find_library("jemalloc"))
    if env is None:
        return
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(sys.executable, [sys.executable, *sys.orig_argv[1:]], env)
