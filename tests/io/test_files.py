"""io/files.py: staged outputs (all or none), the temporary file, the write probe."""

from __future__ import annotations

import errno
from pathlib import Path

import pytest

import fault_tolerance as ft
from fault_tolerance.errors import InputError
from fault_tolerance.io import files as outputs


def test_two_names_of_one_file_are_refused_when_staged(tmp_path):
    target = tmp_path / "a.csv"
    link = tmp_path / "b.csv"
    link.symlink_to(target)
    with pytest.raises(InputError, match="are the same file"), outputs.deferred_outputs():
        outputs.write_text(target, "one")
        outputs.write_text(link, "two")
    assert not target.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["b.csv"]
    with outputs.deferred_outputs() as pending:  # the same name twice: the second wins
        outputs.write_text(target, "one")
        outputs.write_text(target, "two")
        pending.commit()
    assert target.read_text() == "two"


def test_read_only_file_system_is_checked_by_a_probe(monkeypatch, tmp_path):
    def refuse(*a, **k):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(outputs.tempfile, "mkstemp", refuse)
    with pytest.raises(ft.InputError, match="does not accept new files.*Read-only"):
        outputs.check_output_path(tmp_path / "x.png", outputs.FIGURE_SUFFIXES)


def test_disk_full_while_writing_removes_the_temporary_file(tmp_path):
    def write(tmp):
        raise OSError(errno.ENOSPC, "No space left on device")

    target = tmp_path / "x.csv"
    target.write_text("old")
    batch = outputs.OutputBatch([("table", target, (".csv",))])
    with pytest.raises(outputs.OutputError, match="No space left"):
        batch.stage("table", write)
    assert target.read_text() == "old" and list(tmp_path.iterdir()) == [target]


def test_staged_files_wait_for_the_commit(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.png"
    a.write_text("old")
    with outputs.deferred_outputs() as pending:
        outputs.write_text(a, "new")
        batch = outputs.OutputBatch([("--plot", b, outputs.FIGURE_SUFFIXES)])
        batch.stage("--plot", lambda tmp: Path(tmp).write_text("png"))
        assert batch.commit() == [str(b)]
        outputs.write_text(a, "newer")  # a second write to the same file replaces the first
        assert a.read_text() == "old" and not b.exists()
        assert sorted(pending.commit()) == [str(a), str(b)]
    assert a.read_text() == "newer" and b.read_text() == "png"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "b.png"]
    with pytest.raises(RuntimeError), outputs.deferred_outputs() as pending:
        outputs.write_text(a, "lost")
        raise RuntimeError  # e.g. stdout failed: nothing is renamed, the staged file removed
    assert a.read_text() == "newer" and pending.not_written == [str(a)]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "b.png"]
