"""tidy.fileio: atomic writes leave the old file (or none) on failure, and the usual permissions."""

import os
import stat

import pytest

from tidy.fileio import atomic_path, atomic_write, git_revision


def test_atomic_write_text_bytes_and_callable(tmp_path):
    p = tmp_path / "sub" / "a.txt"
    assert atomic_write(p, "hello\n") == p and p.read_text() == "hello\n"
    atomic_write(p, b"\x00\x01")
    assert p.read_bytes() == b"\x00\x01"
    atomic_write(p, lambda tmp: tmp.write_text("from a writer"))
    assert p.read_text() == "from a writer"
    assert sorted(x.name for x in p.parent.iterdir()) == ["a.txt"]  # no temporary left behind


def test_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    p = tmp_path / "a.json"
    p.write_text("old")

    def half_written(tmp):
        tmp.write_text("half")
        raise RuntimeError("interrupted")

    with pytest.raises(RuntimeError):
        atomic_write(p, half_written)
    assert p.read_text() == "old"
    assert [x.name for x in tmp_path.iterdir()] == ["a.json"]
    with pytest.raises(RuntimeError):
        with atomic_path(tmp_path / "new.bin") as tmp:
            tmp.write_bytes(b"x")
            raise RuntimeError("interrupted")
    assert [x.name for x in tmp_path.iterdir()] == ["a.json"]


def test_written_file_has_the_umask_permissions_not_a_private_temporary(tmp_path):
    old = os.umask(0o022)
    try:
        p = atomic_write(tmp_path / "r.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE(p.stat().st_mode) == 0o644


def test_git_revision_outside_a_checkout_is_none(tmp_path):
    assert git_revision(where=tmp_path) is None
