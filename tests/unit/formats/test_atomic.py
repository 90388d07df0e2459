"""Atomic writes and the OutputDir transaction: failures leave nothing half-written and never touch user files."""

from __future__ import annotations

import pytest

from formats.atomic import OutputDir, atomic_write
from formats.errors import WriteError


def test_atomic_write_replaces_only_on_success(tmp_path):
    p = tmp_path / "f.txt"
    p.write_text("old")
    with pytest.raises(RuntimeError), atomic_write(p, "w") as f:
        f.write("new")
        raise RuntimeError("boom")
    assert p.read_text() == "old" and sorted(x.name for x in tmp_path.iterdir()) == ["f.txt"]
    with atomic_write(p, "w") as f:
        f.write("new")
    assert p.read_text() == "new"
    with pytest.raises(WriteError, match="exists"), atomic_write(p, "w", overwrite=False):
        pass
    with pytest.raises(WriteError, match="does not exist"), atomic_write(tmp_path / "missing" / "x.bin"):
        pass


def test_output_dir_rollback_removes_only_what_it_created(tmp_path):
    user = tmp_path / "out" / "keep.txt"
    user.parent.mkdir()
    user.write_text("user data")
    with pytest.raises(RuntimeError), OutputDir(tmp_path / "out") as out:
        with out.open("a.bin") as f:
            f.write(b"1")
        out.mkdir("sub")
        with out.open("sub/b.txt", "w") as f:
            f.write("2")
        raise RuntimeError("failure after two files")
    assert sorted(x.name for x in (tmp_path / "out").iterdir()) == ["keep.txt"]
    with pytest.raises(RuntimeError), OutputDir(tmp_path / "new" / "deep") as out:
        with out.open("x.bin") as f:
            f.write(b"")
        raise RuntimeError
    assert not (tmp_path / "new").exists()


def test_output_dir_refuses_overwrite_unless_asked(tmp_path):
    (tmp_path / "Case.bi4").write_bytes(b"mine")
    with pytest.raises(WriteError, match="refusing to overwrite"), OutputDir(tmp_path) as out:
        out.target("Case.bi4")
    assert (tmp_path / "Case.bi4").read_bytes() == b"mine"
    with OutputDir(tmp_path, overwrite=True) as out:
        with out.open("Case.bi4") as f:
            f.write(b"new")
        with out.open("Case.bi4") as f:  # a file this run wrote may be rewritten
            f.write(b"newer")
    assert (tmp_path / "Case.bi4").read_bytes() == b"newer"
