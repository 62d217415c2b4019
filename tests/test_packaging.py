"""The packaging promises of the README: pins agree, the console script exists, CI calls make
test, and make test runs the lint (ruff) first."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tomllib

import pytest
from drinklib.cli import COMMANDS, build_parser

from conftest import REPO


def _requirements() -> dict[str, str]:
    pins = {}
    for line in (REPO / "requirements.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, version = line.split("==")
            pins[name.lower().replace("_", "-")] = version
    return pins


def _environment_pins() -> dict[str, str]:
    pins = {}
    for line in (REPO / "environment.yml").read_text().splitlines():
        match = re.match(r"^\s+-\s+([A-Za-z0-9_.\-]+)==(\S+)\s*$", line)
        if match:
            pins[match.group(1).lower().replace("_", "-")] = match.group(2)
    return pins


def test_environment_yml_pins_match_requirements():
    requirements, environment = _requirements(), _environment_pins()
    assert requirements, "requirements.txt lists no pins"
    assert environment == requirements


def _pyproject_requirements() -> list[str]:
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    extras = [r for group in project["optional-dependencies"].values() for r in group]
    return project["dependencies"] + [r for r in extras if not r.startswith("drinklib[")]


def test_torch_is_pinned_to_the_local_cpu_build():
    assert _requirements()["torch"] == "2.13.0"


def test_pyproject_gives_ranges_for_every_pinned_package_and_pins_nothing():
    requirements = _pyproject_requirements()
    exact = [r for r in requirements if "==" in r]
    assert not exact, f"exact pins in pyproject.toml (they belong in requirements.txt): {exact}"
    names = {
        re.match(r"[A-Za-z0-9_.\-]+", r).group(0).lower().replace("_", "-") for r in requirements
    }
    assert names == set(_requirements())


def test_ci_runs_the_readme_test_command():
    ci = (REPO / ".ci" / "run").read_text()
    readme = (REPO / "README.md").read_text()
    assert "make test" in ci
    assert "make test" in readme and "make demo" in readme


def _subparsers():
    return next(a for a in build_parser()._actions if a.dest == "command").choices


def test_console_script_lists_every_command():
    names = tuple(COMMANDS)
    assert tuple(_subparsers()) == names
    assert {p.stem for p in (REPO / "drinklib" / "commands").glob("*.py")} - {
        "__init__",
        "arguments",
    } == set(names)
    out = subprocess.run(
        [sys.executable, "-m", "drinklib.cli", "--help"],
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO,
    ).stdout
    listed = re.findall(r"^    (\w+)\s", out, flags=re.M)
    assert tuple(listed) == names


def test_the_lazy_command_list_carries_each_modules_own_help():
    # `drinklib --help` lists the commands from cli.COMMANDS without importing them: the one-line
    # help there must be the one each module registers.
    commands = next(a for a in build_parser()._actions if a.dest == "command")
    registered = {a.dest: a.help for a in commands._choices_actions}
    assert registered == COMMANDS


_IMPORTED = (
    "import sys, runpy; sys.argv = ['drinklib'] + sys.argv[1:]\n"
    "try:\n    runpy.run_module('drinklib.cli', run_name='__main__')\n"
    "except SystemExit:\n    pass\n"
    "print('IMPORTED', sorted(m for m in sys.modules if m.startswith('drinklib.commands.')"
    " or m in ('torch', 'plotly', 'sklearn', 'scipy')))"
)


@pytest.mark.parametrize(
    "argv, allowed",
    [
        (["--help"], set()),
        (["metrics", "--help"], {"drinklib.commands.metrics", "scipy"}),
        (
            ["retarget", "--help"],
            {
                "drinklib.commands.retarget",
                "drinklib.commands.arguments",
                "torch",
                "scipy",
                "sklearn",
            },
        ),
    ],
)
def test_start_up_imports_only_the_command_that_runs(argv, allowed):
    out = subprocess.run(
        [sys.executable, "-c", _IMPORTED, *argv],
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO,
    ).stdout
    imported = set(eval(out.rsplit("IMPORTED", 1)[1]))
    assert imported <= allowed, f"drinklib {' '.join(argv)} imported {imported - allowed}"
    if argv[0] != "--help":
        assert f"drinklib.commands.{argv[0]}" in imported


def test_every_command_and_option_has_help_and_shows_its_default():
    parser = build_parser()
    commands = next(a for a in parser._actions if a.dest == "command")
    helped = {a.dest for a in commands._choices_actions if a.help}
    for name, sub in _subparsers().items():
        assert name in helped, f"drinklib {name} has no one-line help"
        assert sub.description, f"drinklib {name} has no description"
        assert "``" not in sub.description, f"literal backticks in drinklib {name} --help"
        formatter = sub._get_formatter()
        for action in sub._actions:
            if action.dest == "help":
                continue
            assert action.help, f"drinklib {name} {action.option_strings} has no help text"
            no_default = (
                action.required
                or action.default is None
                or action.default is False
                or action.default == []
            )
            if not no_default:
                assert "%(default)s" in formatter._get_help_string(action), (
                    f"drinklib {name} {action.option_strings}: default not shown"
                )


def _make_chromium(tmp_path, uid: str, with_chromium: bool) -> str:
    """``make chromium`` with a PATH holding only a fake ``id`` (and a fake chromium)."""
    bin_dir = tmp_path / f"bin_{uid}_{with_chromium}"
    bin_dir.mkdir()
    for name, body in [("id", f"echo {uid}"), *([("chromium", "exit 0")] if with_chromium else [])]:
        tool = bin_dir / name
        tool.write_text(f"#!/bin/sh\n{body}\n")
        tool.chmod(0o755)
    make = shutil.which("make")
    assert make, "make is not installed"
    return subprocess.run(
        [make, "--no-print-directory", "chromium"],
        cwd=REPO,
        check=True,
        capture_output=True,
        text=True,
        env={"PATH": str(bin_dir)},
    ).stdout


def test_make_says_how_to_install_chromium_when_it_cannot(tmp_path):
    assert "sudo apt-get install -y chromium" in _make_chromium(tmp_path, "1000", False)
    assert _make_chromium(tmp_path, "1000", True).strip() == ""


def test_ci_only_calls_make_test():
    lines = [
        line
        for line in (REPO / ".ci" / "run").read_text().splitlines()
        if line.strip() and not line.startswith("#")
    ]
    assert lines[-1] == "make test" and "set -euo pipefail" in lines


LINT_PATHS = "drinklib tests benchmarks notebooks"


def _recipe(target: str) -> list[str]:
    """The recipe lines (tab-indented, after ``target:``) of one Makefile rule."""
    lines = (REPO / "Makefile").read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"{target}:"))
    recipe = []
    for line in lines[start + 1 :]:
        if not line.startswith("\t"):
            break
        recipe.append(line.strip())
    return recipe


def test_make_test_runs_ruff_check_and_format_check_before_pytest():
    recipe = _recipe("test")
    check = f"$(VENV)/bin/ruff check {LINT_PATHS}"
    form = f"$(VENV)/bin/ruff format --check {LINT_PATHS}"
    assert check in recipe, f"make test does not run `{check}`: {recipe}"
    assert form in recipe, f"make test does not run `{form}`: {recipe}"
    pytest_line = next(i for i, line in enumerate(recipe) if "/bin/pytest" in line)
    assert recipe.index(check) < pytest_line and recipe.index(form) < pytest_line


def test_ruff_is_pinned_and_the_venv_runs_that_version():
    pin = _requirements()["ruff"]
    ruff = REPO / ".venv" / "bin" / "ruff"
    if not ruff.is_file():
        pytest.skip(f"no {ruff} (make test installs it)")
    version = subprocess.run([ruff, "--version"], check=True, capture_output=True, text=True)
    assert version.stdout.split() == ["ruff", pin]
