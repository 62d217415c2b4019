"""Atomic writes: the target appears whole or not at all, with ordinary permissions."""

from __future__ import annotations

import os

import pytest
from drinklib.fileio import FileSet, atomic_write, atomic_write_text, write_file_set


def test_failed_write_leaves_neither_target_nor_temporary(tmp_path):
    target = tmp_path / "out.txt"
    with pytest.raises(RuntimeError), atomic_write(target) as f:
        f.write("half")
        raise RuntimeError("interrupted")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_failed_rewrite_keeps_the_old_content(tmp_path):
    target = tmp_path / "out.txt"
    atomic_write_text(target, "old\n")
    with pytest.raises(RuntimeError), atomic_write(target) as f:
        f.write("new")
        raise RuntimeError("interrupted")
    assert target.read_text() == "old\n"


def test_written_file_has_the_umask_mode(tmp_path):
    target = tmp_path / "out.txt"
    old = os.umask(0o022)
    try:
        atomic_write_text(target, "x")
    finally:
        os.umask(old)
    assert target.stat().st_mode & 0o777 == 0o644


def test_an_output_path_that_cannot_be_written_is_refused_before_anything_is_written(tmp_path):
    folder = tmp_path / "folder"
    folder.mkdir()
    a_file = tmp_path / "a_file"
    a_file.write_text("keep")
    with pytest.raises(IsADirectoryError, match="expected a file path") as exc:
        atomic_write_text(folder, "x")
    assert exc.value.filename == str(folder)
    with pytest.raises(
        NotADirectoryError, match=f"expected a folder to write {a_file}/x/y.json into"
    ) as exc:
        atomic_write_text(a_file / "x" / "y.json", "x")
    assert exc.value.filename == str(a_file)
    with pytest.raises(NotADirectoryError, match="is a file; expected a folder: '"):
        write_file_set(a_file, {"r.json": "{}"})
    with FileSet() as files, pytest.raises(NotADirectoryError):
        files.stage_directory(a_file)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "folder"]
    assert a_file.read_text() == "keep" and not any(folder.iterdir())
