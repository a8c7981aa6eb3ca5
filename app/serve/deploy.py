"""The explorer on every core: the shipped nginx recipe (``docs/deploy/nginx.conf``) in front
of several ``vibring serve`` processes, started for real (the balancer test, the room
benchmark). Imports nothing of Panel's."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]  # (app/serve/deploy.py → the checkout)
RECIPE = ROOT / "docs" / "deploy" / "nginx.conf"
#: The backends the recipe lists, in order.
RECIPE_BACKENDS = (5007, 5008)
#: How often the recipe names each backend (:func:`render_recipe` checks it).
RECIPE_MENTIONS = 4
#: One line per request in the access log of :func:`render_recipe`: what went where.
LOG_FORMAT = "'$request_method $uri $status up=$upstream_addr cookie=$cookie_vibring_backend'"


def nginx_path() -> str:
    return shutil.which("nginx") or "/usr/sbin/nginx"


def render_recipe(proxy: int, backends: list[int], workdir: Path) -> str:
    """The shipped recipe with these ports (as many backends as it lists), its access log
    (:data:`LOG_FORMAT`) and temporary files in ``workdir``."""
    if len(backends) != len(RECIPE_BACKENDS):
        raise ValueError(f"backends: the recipe lists {len(RECIPE_BACKENDS)}; got "
                         f"{len(backends)}")
    text = RECIPE.read_text()
    for default, port in zip(RECIPE_BACKENDS, backends):
        # the pool, its own group, the other's backup and the map
        if text.count(f"127.0.0.1:{default}") != RECIPE_MENTIONS:
            raise ValueError(f"{RECIPE} no longer lists 127.0.0.1:{default} "
                             f"{RECIPE_MENTIONS} times")
        text = text.replace(f"127.0.0.1:{default}", f"127.0.0.1:{port}")
    if text.count("listen 8080;") != 1:
        raise ValueError(f"{RECIPE} no longer listens on 8080 once")
    text = text.replace("listen 8080;", f"listen 127.0.0.1:{proxy};")
    local = "".join(f"    {kind}_temp_path {workdir}/{kind};\n"
                    for kind in ("client_body", "proxy", "fastcgi", "uwsgi", "scgi"))
    return text.replace("http {\n", f"http {{\n    log_format routed {LOG_FORMAT};\n"
                                    f"    access_log {workdir}/access.log routed;\n{local}", 1)


@dataclass
class Balanced:
    """A running balanced explorer: the proxy's ``url``, the backends' ``ports`` and
    processes, nginx's ``access_log`` and each backend's log (stdout and stderr)."""

    url: str
    ports: list
    backends: list
    access_log: Path
    backend_logs: list


@contextmanager
def balanced_explorer(serve_args: tuple = (), workdir: str | None = None,
                      cwd: Path = ROOT, env: dict | None = None):
    """Two ``vibring serve --use-xheaders`` processes behind nginx with the shipped recipe,
    until the block ends; the explorer of the checkout at ``cwd`` (a benchmark's other
    revision), run with ``env``. Needs nginx (``apt-get install nginx-light``)."""
    from app.headless import free_port, wait_until_live

    nginx = nginx_path()
    if not os.path.exists(nginx):
        raise FileNotFoundError(f"nginx is not installed at {nginx}")
    with tempfile.TemporaryDirectory() as scratch:
        work = Path(workdir or scratch)
        proxy, ports = free_port(), [free_port() for _ in RECIPE_BACKENDS]
        logs = [work / f"backend-{port}.log" for port in ports]
        procs, files = [], []
        try:
            for port, log in zip(ports, logs):
                files.append(log.open("w"))
                procs.append(subprocess.Popen(
                    [sys.executable, "-m", "app", "serve", "--port", str(port),
                     "--use-xheaders", "--allow-websocket-origin", f"127.0.0.1:{proxy}",
                     *serve_args], cwd=cwd, env=env, stdout=files[-1],
                    stderr=subprocess.STDOUT))
            for port in ports:
                wait_until_live(f"http://127.0.0.1:{port}/liveness", 60.0)
            conf = work / "nginx.conf"
            conf.write_text(render_recipe(proxy, ports, work))
            files.append((work / "nginx.out").open("w"))
            procs.append(subprocess.Popen(
                [nginx, "-c", str(conf), "-p", f"{work}/", "-e", str(work / "nginx.log"),
                 "-g", f"daemon off; pid {work}/nginx.pid;"],
                stdout=files[-1], stderr=subprocess.STDOUT))
            wait_until_live(f"http://127.0.0.1:{proxy}/liveness", 20.0)
            yield Balanced(f"http://127.0.0.1:{proxy}", ports, procs[:len(ports)],
                           work / "access.log", logs)
        finally:
            for p in procs:
                p.terminate()
            for p in procs:
                try:
                    p.wait(timeout=15)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
            for f in files:
                f.close()
