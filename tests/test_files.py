"""Atomic file writes (aerohandling.core.files): all or nothing, nothing left behind."""

from __future__ import annotations

import os
import stat
import sys

import pytest

from aerohandling.core import files
from aerohandling.core.files import atomic_write, atomic_write_bytes, atomic_write_text


def _names(folder):
    return sorted(p.name for p in folder.iterdir())


def test_text_and_bytes_are_written_whole_into_a_new_folder(tmp_path):
    p = atomic_write_text(tmp_path / "new" / "a.json", '{"x": 1}\r\nµ\n')
    assert p == tmp_path / "new" / "a.json"
    assert p.read_bytes() == '{"x": 1}\r\nµ\n'.encode()  # UTF-8, line ends untouched
    b = atomic_write_bytes(str(tmp_path / "b.bin"), b"\x00\x01\xff")
    assert b.read_bytes() == b"\x00\x01\xff"
    assert _names(tmp_path) == ["b.bin", "new"] and _names(tmp_path / "new") == ["a.json"]


def test_a_streaming_writer_gets_an_open_file(tmp_path):
    def write(fh):
        for i in range(3):
            fh.write(f"{i},")

    assert atomic_write(tmp_path / "s.csv", write).read_text() == "0,1,2,"
    atomic_write(tmp_path / "s.bin", lambda fh: fh.write(b"ab"), binary=True)
    assert (tmp_path / "s.bin").read_bytes() == b"ab"


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_a_failing_writer_leaves_the_old_file_and_no_temporary(tmp_path, error):
    p = tmp_path / "out.txt"
    p.write_text("old")

    def write(fh):
        fh.write("half of the new cont")
        raise error("writer failed")

    with pytest.raises(error, match="writer failed"):
        atomic_write(p, write)
    assert p.read_text() == "old" and _names(tmp_path) == ["out.txt"]
    with pytest.raises(TypeError):
        atomic_write_bytes(p, "not bytes")  # type: ignore[arg-type]
    assert p.read_text() == "old" and _names(tmp_path) == ["out.txt"]


def test_a_failing_rename_or_sync_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    p = tmp_path / "out.txt"
    p.write_text("old")

    def boom(*args):
        raise OSError("disk full")

    monkeypatch.setattr(files.os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        atomic_write_text(p, "new")
    assert p.read_text() == "old" and _names(tmp_path) == ["out.txt"]
    monkeypatch.undo()
    monkeypatch.setattr(files.os, "fsync", boom)
    with pytest.raises(OSError, match="disk full"):
        atomic_write_text(p, "new")
    assert p.read_text() == "old" and _names(tmp_path) == ["out.txt"]


def test_an_unknown_encoding_fails_cleanly(tmp_path):
    with pytest.raises(LookupError):
        atomic_write_text(tmp_path / "x.txt", "text", encoding="no-such-codec")
    assert _names(tmp_path) == []


def test_the_file_and_its_folder_are_synced_before_and_after_the_rename(tmp_path, monkeypatch):
    calls = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd):
        calls.append(("fsync", stat.S_ISDIR(os.fstat(fd).st_mode)))
        real_fsync(fd)

    def replace(src, dst):
        calls.append(("replace", os.path.dirname(src) == os.path.dirname(dst)))
        real_replace(src, dst)

    monkeypatch.setattr(files.os, "fsync", fsync)
    monkeypatch.setattr(files.os, "replace", replace)
    atomic_write_text(tmp_path / "x.txt", "text")
    expect = [("fsync", False), ("replace", True)]
    if sys.platform != "win32":
        expect.append(("fsync", True))
    assert calls == expect


def test_the_temporary_name_is_fresh_and_hidden(tmp_path, monkeypatch):
    monkeypatch.setattr(files.secrets, "token_hex", lambda n: "same")
    (tmp_path / ".x.txt.same.tmp").write_text("someone else's")
    with pytest.raises(FileExistsError):
        atomic_write_text(tmp_path / "x.txt", "text")
    assert (tmp_path / ".x.txt.same.tmp").read_text() == "someone else's"
    monkeypatch.undo()
    atomic_write_text(tmp_path / "x.txt", "text")
    assert _names(tmp_path) == [".x.txt.same.tmp", "x.txt"]


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX file modes")
def test_the_new_file_has_the_usual_mode(tmp_path):
    old = os.umask(0o027)
    try:
        p = atomic_write_text(tmp_path / "m.txt", "text")
    finally:
        os.umask(old)
    assert stat.S_IMODE(p.stat().st_mode) == 0o640


def _ro_tmpfs(path):
    """A real read-only file system at ``path`` (root can write through chmod), or skip."""
    import subprocess

    path.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(path)],
                       capture_output=True)  # fmt: skip
    if r.returncode != 0:
        pytest.skip(f"cannot mount a read-only tmpfs here: {r.stderr.decode().strip()}")
    return path


def test_check_writable_dir(tmp_path):
    import subprocess

    from aerohandling.core.files import OutputDirError, check_writable_dir

    assert check_writable_dir(tmp_path) == tmp_path
    assert check_writable_dir(tmp_path / "new" / "sub") == tmp_path / "new" / "sub"
    assert not (tmp_path / "new").exists()  # not created
    assert list(tmp_path.iterdir()) == []  # the probe is gone
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputDirError, match=r"--out .*f is not a folder"):
        check_writable_dir(tmp_path / "f")
    with pytest.raises(OutputDirError, match=r"inside .*f, which is not a folder"):
        check_writable_dir(tmp_path / "f" / "x", what="--out")
    ro = _ro_tmpfs(tmp_path / "ro")
    try:
        with pytest.raises(OutputDirError, match=r"ro/a: cannot write in .*Read-only file system"):
            check_writable_dir(ro / "a")
    finally:
        subprocess.run(["umount", str(ro)], check=True)
