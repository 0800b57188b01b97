"""quadsim.atomic: the old file survives every failure, and no temporary is left behind."""

from __future__ import annotations

import os

import pytest

from quadsim.atomic import atomic_path, atomic_write, check_writable, same_file


def test_writes_the_whole_file_and_leaves_nothing_else(tmp_path) -> None:
    target = tmp_path / "out.csv"
    with atomic_write(target, newline="") as f:
        f.write("a,b\n1,2\n")
        assert not target.exists()  # the target appears only complete
    assert target.read_text() == "a,b\n1,2\n"
    assert os.listdir(tmp_path) == ["out.csv"]
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask  # as a plain open() would make it, not 0600


def test_a_failure_inside_keeps_the_old_file_and_removes_the_temporary(tmp_path) -> None:
    target = tmp_path / "out.csv"
    target.write_text("old\n")
    for exc in (RuntimeError("boom"), KeyboardInterrupt()):
        with pytest.raises(type(exc)), atomic_write(target) as f:
            f.write("half a ro")
            raise exc
        assert target.read_text() == "old\n"
        assert os.listdir(tmp_path) == ["out.csv"]


def test_atomic_path_keeps_the_suffix_and_needs_the_file(tmp_path) -> None:
    target = tmp_path / "v.mp4"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".v.mp4.") and tmp.suffix == ".mp4"
        tmp.write_bytes(b"x")
    assert target.read_bytes() == b"x"
    with pytest.raises(FileNotFoundError) as e, atomic_path(target) as tmp:
        tmp.unlink()  # a writer that made nothing: the old file stays
    assert e.value.filename == str(target) and target.read_bytes() == b"x"
    assert os.listdir(tmp_path) == ["v.mp4"]


def test_bad_targets_fail_before_any_work_naming_the_target(tmp_path) -> None:
    (tmp_path / "f").write_text("")
    cases = [(tmp_path, IsADirectoryError), (tmp_path / "no" / "x.csv", FileNotFoundError),
             (tmp_path / "f" / "x.csv", NotADirectoryError)]
    for path, err in cases:
        with pytest.raises(err) as e:
            check_writable(path)
        assert e.value.filename == str(path)
        with pytest.raises(err), atomic_write(path):
            pytest.fail("the body must not run")  # pragma: no cover
    assert sorted(os.listdir(tmp_path)) == ["f"]


def test_same_file_sees_through_spellings(tmp_path) -> None:
    a = tmp_path / "a.sqlite"
    a.write_text("")
    assert same_file(a, tmp_path / "." / "a.sqlite")
    os.symlink(a, tmp_path / "l")
    assert same_file(a, tmp_path / "l")
    assert not same_file(a, tmp_path / "missing")


def test_full_disk_raises_keeps_the_old_file_and_no_temporary(tiny_fs) -> None:
    target = tiny_fs / "out.csv"
    target.write_text("old,good\n")
    with pytest.raises(OSError) as e, atomic_write(target) as f:
        f.write("x" * 200_000)  # three times the 64 KiB file system
    assert e.value.errno == 28 and e.value.filename == str(target)  # ENOSPC, naming the target
    assert target.read_text() == "old,good\n"
    assert os.listdir(tiny_fs) == ["out.csv"]
