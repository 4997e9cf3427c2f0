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


@pytest.fixture
def umask_022():
    """The process's umask 022 (a shared lecture server's usual one) for the test, then the one before."""
    import os

    before = os.umask(0o022)
    yield
    os.umask(before)


def test_a_new_file_gets_the_mode_of_a_plain_write_and_an_existing_one_keeps_its_own(tmp_path, umask_022):
    """The temporary name is private (mkstemp's 0600); the file renamed into place is not: a new file is
    0666 less the umask, as ``open(path, "w")`` would leave it, and a file written again keeps its mode."""
    import os
    import stat

    new = atomic_write(tmp_path / "new.csv", lambda handle: handle.write("x\n"), binary=False)
    assert stat.S_IMODE(os.stat(new).st_mode) == 0o644
    (tmp_path / "plain.csv").write_text("x\n")
    assert stat.S_IMODE(os.stat(tmp_path / "plain.csv").st_mode) == 0o644        # what a plain write leaves
    kept = tmp_path / "kept.csv"
    kept.write_text("old")
    os.chmod(kept, 0o640)
    atomic_write(kept, lambda handle: handle.write(b"new"))
    assert stat.S_IMODE(os.stat(kept).st_mode) == 0o640 and kept.read_bytes() == b"new"


def test_what_the_command_line_writes_is_readable_by_others_under_umask_022(tmp_path, umask_022, capsys):
    """A run's history file and a small study's folder — its units, report, tables and figures — as a lecturer
    on a shared server expects them: files 0644 and folders 0755, none left private."""
    import os
    import stat

    from explorer.cli import main

    assert main(["run", "--out", str(tmp_path / "run.csv")]) == 0
    assert main(["study", "--paper", "--speeds", "100:102.16:1.08", "--profiles", "2", "--workers", "1",
                 "--out", str(tmp_path / "paper")]) == 0
    capsys.readouterr()
    paths = [tmp_path / "run.csv", *sorted((tmp_path / "paper").rglob("*"))]
    assert any(p.suffix == ".png" for p in paths) and any(p.name == "report.md" for p in paths)
    for path in paths:
        expected = 0o755 if path.is_dir() else 0o644
        assert stat.S_IMODE(os.stat(path).st_mode) == expected, path
