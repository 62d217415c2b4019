"""Every notebook runs top to bottom with its smoke parameters (jupytext -> papermill)."""

from __future__ import annotations

import ast
import json

import jupytext
import papermill
import pytest

from conftest import REPO

NOTEBOOKS = sorted((REPO / "notebooks").glob("[0-9][0-9]_*.py"))
KNOWN_BROKEN: dict[str, str] = {}  # notebook stem -> why its SMOKE run is expected to fail
SMOKE_CASES = [
    pytest.param(p, id=p.stem, marks=pytest.mark.xfail(reason=KNOWN_BROKEN[p.stem], strict=False))
    if p.stem in KNOWN_BROKEN
    else pytest.param(p, id=p.stem)
    for p in NOTEBOOKS
]


@pytest.mark.notebook
@pytest.mark.parametrize("source", SMOKE_CASES)
def test_notebook_runs_with_smoke_parameters(source, tmp_path):
    notebook = jupytext.read(source)
    tags = [cell.metadata.get("tags", []) for cell in notebook.cells]
    assert any("parameters" in t for t in tags), f"{source.name} has no cell tagged 'parameters'"
    ipynb = tmp_path / f"{source.stem}.ipynb"
    jupytext.write(notebook, ipynb)
    executed = tmp_path / f"{source.stem}.out.ipynb"
    papermill.execute_notebook(
        str(ipynb),
        str(executed),
        parameters={"SMOKE": True, "OUTPUT_DIR": str(tmp_path / "out")},
        kernel_name="python3",
        cwd=str(REPO / "notebooks"),
        progress_bar=False,
    )
    cells = json.loads(executed.read_text())["cells"]
    errors = [
        o
        for c in cells
        if c["cell_type"] == "code"
        for o in c.get("outputs", [])
        if o.get("output_type") == "error"
    ]
    assert not errors
    assert any(c.get("outputs") for c in cells if c["cell_type"] == "code"), (
        "notebook showed nothing"
    )


@pytest.mark.parametrize("source", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_defines_no_functions_or_classes(source):
    """Notebooks narrate library calls; logic they need lives in drinklib (one home per idea)."""
    cells = [c.source for c in jupytext.read(source).cells if c.cell_type == "code"]
    definitions = [
        f"{type(node).__name__} {getattr(node, 'name', '<lambda>')}"
        for cell in cells
        for node in ast.walk(ast.parse(cell))
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda))
    ]
    assert definitions == [], f"{source.name} defines {definitions}"


@pytest.mark.parametrize("source", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_saving_from_lab_leaves_the_paired_py_unchanged(source):
    """What JupyterLab adds on save (language_info, per-cell editable / execution / collapsed
    flags, another jupytext version) must not show up in the tracked .py pair."""
    notebook = jupytext.read(source)
    notebook.metadata["language_info"] = {"name": "python", "version": "3.11.7"}
    notebook.metadata["jupytext"].setdefault("text_representation", {})["jupytext_version"] = "9.9"
    for cell in notebook.cells:
        cell.metadata.update(
            {
                "editable": True,
                "jp-MarkdownHeadingCollapsed": True,
                "execution": {"iopub.execute_input": "2026-01-01T00:00:00Z"},
            }
        )
    assert jupytext.writes(notebook, fmt="py:percent") == source.read_text()
