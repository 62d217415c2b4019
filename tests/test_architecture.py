"""The package layering and the size limits of docs/architecture.md, read from the source (ast).

* Imports point down: a package imports only itself, the shared modules and packages below it in
  :data:`LAYERS` (lazy imports inside functions included).
* No import cycle between modules at import time (module-level imports).
* No library file over :data:`MAX_FILE_LINES` lines, no function over :data:`MAX_FUNCTION_LINES`.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "drinklib"
SHARED = ("__init__", "conventions", "errors", "fileio", "signals", "orientation", "desk")
"""Modules at the top of ``drinklib/`` that any package may import."""
LAYERS = (
    "io",
    "reconstruct",
    "prep",
    "synth",
    "robot",
    "viz",
    "learn",
    "analysis",
    "studies",
    "app",
    "commands",
    "cli",
)
"""Bottom to top: each may import the shared modules and the packages before it."""
MAX_FILE_LINES = 600
MAX_FUNCTION_LINES = 80
PENDING: dict[str, str] = {}
"""Functions over the limit that their owners are splitting now: each must still be too long
(the test fails once one is split, so the list cannot go stale) -- remove it then."""
PENDING_FILES: dict[str, str] = {}
"""Library files over the limit, on the same terms as :data:`PENDING`."""


def _modules() -> list[Path]:
    return sorted(p for p in ROOT.rglob("*.py") if "__pycache__" not in p.parts)


def _rel(path: Path) -> str:
    return path.relative_to(ROOT.parent).as_posix()


def _unit(path: Path) -> str:
    """The layer unit of a module: its package, or its own name for a top-level module."""
    parts = path.relative_to(ROOT).with_suffix("").parts
    return parts[0]


def _imports(path: Path, *, top_level_only: bool = False) -> list[tuple[int, str]]:
    """``(line, module)`` of every ``drinklib`` import in ``path`` (relative ones resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = ".".join(path.relative_to(ROOT.parent).with_suffix("").parts[:-1])
    nodes = tree.body if top_level_only else ast.walk(tree)
    out = []
    for node in nodes:
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([node.module] if node.module else []))
            out.append((node.lineno, base))
            out += [(node.lineno, f"{base}.{a.name}") for a in node.names]
    return [(line, m) for line, m in out if m == "drinklib" or m.startswith("drinklib.")]


def _rank(unit: str) -> int:
    return -1 if unit in SHARED else LAYERS.index(unit)


def test_every_package_and_top_level_module_has_a_layer():
    units = {_unit(p) for p in _modules()}
    assert units <= set(SHARED) | set(LAYERS), units - set(SHARED) - set(LAYERS)


def test_no_package_imports_one_above_it():
    wrong = []
    for path in _modules():
        mine = _unit(path)
        for line, module in _imports(path):
            parts = module.split(".")
            target = parts[1] if len(parts) > 1 else "__init__"
            if target not in set(SHARED) | set(LAYERS):
                continue  # a name imported from drinklib/__init__ (``__version__``)
            if (
                target != mine
                and _rank(target) >= max(_rank(mine), 0)
                and not (mine in SHARED and target in SHARED)
            ):
                wrong.append(f"{_rel(path)}:{line} ({mine}) imports {module} ({target})")
    assert not wrong, "imports against the layering:\n" + "\n".join(wrong)


def test_no_import_cycle_between_modules_at_import_time():
    names = {
        ".".join(p.relative_to(ROOT.parent).with_suffix("").parts).removesuffix(".__init__"): p
        for p in _modules()
    }
    graph = {
        name: {m for _, m in _imports(path, top_level_only=True) if m in names and m != name}
        for name, path in names.items()
    }
    state: dict[str, int] = {}

    def visit(node, trail):
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                pytest.fail("import cycle: " + " -> ".join(trail[trail.index(nxt) :] + [nxt]))
            if nxt not in state:
                visit(nxt, trail + [nxt])
        state[node] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])


def _long_files() -> dict[str, int]:
    return {
        _rel(p): n
        for p in _modules()
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_FILE_LINES
    }


def test_no_library_file_over_the_line_limit():
    long = {k: n for k, n in _long_files().items() if k not in PENDING_FILES}
    assert not long, f"files over {MAX_FILE_LINES} lines: {long}"


def _long_functions() -> dict[str, int]:
    out = {}
    for path in _modules():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    out[f"{_rel(path)}:{node.name}"] = n
    return out


def test_no_function_over_the_line_limit():
    long = {k: n for k, n in _long_functions().items() if k not in PENDING}
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines: {long}"


def test_the_pending_lists_name_only_what_is_still_too_long():
    done = sorted(set(PENDING) - set(_long_functions()))
    assert not done, f"now within {MAX_FUNCTION_LINES} lines, remove from PENDING: {done}"
    done = sorted(set(PENDING_FILES) - set(_long_files()))
    assert not done, f"now within {MAX_FILE_LINES} lines, remove from PENDING_FILES: {done}"


@pytest.mark.parametrize(
    "source, bad",
    [
        ("from drinklib.studies.crossval import crossval\n", True),  # learn -> studies: up
        ("from drinklib.prep.dataset import load_dataset\n", False),  # learn -> prep: down
        ("def f():\n    from drinklib.app import figures\n", True),  # a lazy import counts too
        ("from drinklib import errors\n", False),  # shared
    ],
)
def test_the_layer_check_sees_an_upward_import(tmp_path, source, bad):
    fake = tmp_path / "drinklib"
    (fake / "learn").mkdir(parents=True)
    (fake / "learn" / "probe.py").write_text(source)
    globals()["ROOT"], saved = fake, ROOT
    try:
        if bad:
            with pytest.raises(AssertionError, match="imports against the layering"):
                test_no_package_imports_one_above_it()
        else:
            test_no_package_imports_one_above_it()
    finally:
        globals()["ROOT"] = saved
