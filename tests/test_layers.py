"""Clean layers: the core needs numpy, scipy and param only, and no module imports in a circle."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("vibring_core", "app")


def _modules():
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            yield ".".join(parts[:-1] if path.stem == "__init__" else parts), path


def _imports(name: str, path: Path) -> set[str]:
    """Every project module ``name`` imports, at any depth of the file (lazy ones too)."""
    package = name if path.stem == "__init__" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: up level − 1 packages from this module's own
                up = package.split(".")[:len(package.split(".")) - (node.level - 1)]
                base = ".".join([*up, *([base] if base else [])])
            targets = [base] + [f"{base}.{alias.name}" for alias in node.names]
        else:
            continue
        out.update(t for t in targets if t.split(".")[0] in PACKAGES)
    known = dict(_modules())
    return {t for t in out if t in known and t != name}


def test_the_core_imports_no_app_panel_or_bokeh_even_lazily():
    for name, path in _modules():
        if not name.startswith("vibring_core"):
            continue
        text = path.read_text()
        tree = ast.parse(text)
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                         else [node.module or ""])
                for n in names:
                    assert n.split(".")[0] not in ("app", "panel", "bokeh", "playwright"), (
                        f"{name} imports {n}")


@pytest.mark.slow
def test_importing_the_whole_core_loads_neither_panel_nor_bokeh():
    names = [n for n, _ in _modules() if n.startswith("vibring_core")]
    code = (f"import sys; import {', '.join(names)}; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('app', 'panel', 'bokeh', 'tornado', 'playwright')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


@pytest.mark.slow
def test_the_headless_commands_of_the_cli_load_no_panel():
    code = ("import sys; from app.cli import main; main(['spectra', '--points', '11', "
            "'--output', '/dev/null']); print(sorted(m for m in sys.modules if m.split('.')[0]"
            " in ('panel', 'bokeh', 'playwright')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_there_is_no_import_circle_in_the_tree():
    graph = {name: _imports(name, path) for name, path in _modules()}
    assert graph["app.cli"] >= {"vibring_core.design"}, "the graph sees imports"
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt in graph.get(node, ()):
            if nxt == node.split(".")[0]:  # a module importing its own package's __init__
                continue
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt):] + [nxt]
                pytest.fail("import circle: " + " → ".join(cycle))
            if nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for node in graph:
        if node not in state:
            visit(node)


@pytest.mark.slow
def test_private_names_do_not_cross_modules():
    """``from x import _name`` and ``module._name`` of another project module appear nowhere
    (tests, benchmarks and the app included)."""
    offenders = []
    files = [p for _, p in _modules()] + sorted((ROOT / "tests").glob("*.py")) + sorted(
        (ROOT / "benchmarks").glob("*.py"))
    for path in files:
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] in PACKAGES:
                offenders += [f"{path.name}: {a.name}" for a in node.names
                              if a.name.startswith("_") and not a.name.startswith("__")]
            if (isinstance(node, ast.Attribute) and node.attr.startswith("_")
                    and not node.attr.startswith("__") and isinstance(node.value, ast.Name)
                    and node.value.id in {"stack", "cage", "driveline", "study", "peaks",
                                          "checks", "design", "export", "series", "plots",
                                          "controls", "state", "internals", "links"}):
                offenders.append(f"{path.name}: {node.value.id}.{node.attr}")
    assert offenders == []


def test_bounds_are_declared_in_one_place():
    """Each input's bounds, slider range and step live on Design, nowhere else."""
    for name, path in _modules():
        if name == "vibring_core.design":
            continue
        text = path.read_text()
        for needle in ("softbounds=", "fixed_start=0", "start=0.05", "(0.05, 0.99)"):
            assert needle not in text, f"{needle} in {name}"


def test_two_pi_and_decibels_are_defined_once():
    defined = [name for name, path in _modules()
               if "TWO_PI = " in path.read_text() or "def decibels(" in path.read_text()]
    assert defined == ["vibring_core.units"]
    uses = [name for name, path in _modules() if "20.0 * np.log10" in path.read_text()
            or "20 * np.log10" in path.read_text()]
    assert uses == ["vibring_core.units"]


def test_the_page_never_imports_the_servers_runtime():
    """The house (issue 26): the page (``app.ui``) and every module it reaches, lazy imports
    too, never import the runtime (``app.serve``); the runtime takes from the page only the
    explorer it serves (``app.serve.server.serve_page`` wires each session's lifecycle)."""
    graph = {name: _imports(name, path) for name, path in _modules()}
    page = [name for name in graph if name.startswith("app.ui")]
    assert "app.ui.page" in page and len(page) > 20
    reached, todo = set(), list(page)
    while todo:
        name = todo.pop()
        if name in reached:
            continue
        reached.add(name)
        todo.extend(graph.get(name, ()))
    runtime = sorted(name for name in reached if name.startswith("app.serve"))
    assert runtime == [], runtime
    from_page = {target for name, targets in graph.items() if name.startswith("app.serve")
                 for target in targets if target.startswith("app.ui")}
    assert from_page == {"app.ui.page"}, from_page


def test_every_package_of_the_tree_is_one_the_project_installs():
    """A sub-package left out of ``[tool.setuptools] packages`` is missing from a wheel (the
    Dockerfile's install) though an editable checkout still imports it."""
    import tomllib

    declared = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
                   ["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for package in PACKAGES
             for p in (ROOT / package).rglob("__init__.py")}
    assert found == declared
