"""Atomic writing (engine.files): a file is either complete or absent, never half written."""

from __future__ import annotations

import errno

import pytest

from engine.files import atomic_file, atomic_write


def test_a_completed_write_replaces_the_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    atomic_write(target, lambda handle: handle.write("new"), binary=False)
    assert target.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


@pytest.mark.parametrize("error", [KeyboardInterrupt, ValueError])
def test_an_interrupted_write_leaves_the_old_file_and_no_temporary(tmp_path, error):
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")

    def write(handle):
        handle.write(b"half of it")
        raise error()

    with pytest.raises(error):
        atomic_write(target, write)
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.bin"]


def test_a_disk_error_names_the_file_asked_for_not_the_temporary(tmp_path):
    target = tmp_path / "recording.rrd"
    with pytest.raises(OSError) as raised:
        with atomic_file(target) as temporary:
            raise OSError(errno.ENOSPC, "No space left on device", str(temporary))
    assert raised.value.filename == str(target) and raised.value.errno == errno.ENOSPC
    assert not any(tmp_path.iterdir())
