"""The suite's own synchronisation helpers fail loudly instead of passing when nothing happens."""

from __future__ import annotations

import io
import subprocess
import sys

import pytest

from waiting import LineReader, wait_until


def test_wait_until_returns_the_first_truthy_value():
    calls = iter([0, None, "", 7, 8])
    assert wait_until(lambda: next(calls), timeout=10, what="a value") == 7


def test_wait_until_fails_loudly_on_timeout():
    with pytest.raises(AssertionError, match=r"timed out after 0.05 s waiting for the impossible"):
        wait_until(lambda: False, timeout=0.05, what="the impossible")


def test_line_reader_finds_a_line_and_keeps_everything():
    reader = LineReader(io.StringIO("starting\nready: 42\ndone\n"))
    assert reader.wait_for("ready") == "ready: 42\n"
    assert reader.read_all() == "starting\nready: 42\ndone\n"


def test_line_reader_fails_when_the_stream_ends_without_the_line():
    reader = LineReader(io.StringIO("one\ntwo\n"))
    with pytest.raises(AssertionError, match="the stream ended before a line with 'three'"):
        reader.wait_for("three")


def test_line_reader_fails_loudly_on_timeout():
    process = subprocess.Popen([sys.executable, "-c", "import sys, time; print('hello', flush=True); time.sleep(60)"],
                               stdout=subprocess.PIPE, text=True)
    try:
        reader = LineReader(process.stdout)
        assert reader.wait_for("hello") == "hello\n"
        with pytest.raises(AssertionError, match="timed out after 0.2 s waiting for a line with 'never'"):
            reader.wait_for("never", timeout=0.2)
    finally:
        process.kill()
        process.wait()
