"""Synchronisation helpers for tests that wait, stream or interrupt.

A test never waits for a fixed time: it waits until something it can observe happens
(a file appears, a line is printed, a server-side value changes) and fails loudly,
naming what it waited for, when that does not happen within the timeout. The timeout
only bounds a failure; it never decides whether a test passes.
"""

from __future__ import annotations

import queue
import threading
import time
from typing import Callable, TypeVar

T = TypeVar("T")

TIMEOUT_S = 120.0   # generous: CI runs on a busy two-core machine; only a failing test waits this long
POLL_S = 0.01


def wait_until(condition: Callable[[], T], timeout: float = TIMEOUT_S, what: str = "the condition") -> T:
    """Poll ``condition()`` until it returns a truthy value and return that value.

    Raises ``AssertionError("timed out after <timeout> s waiting for <what>")`` if it never does.
    """
    end = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() >= end:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(POLL_S)


class LineReader:
    """Reads a text stream (e.g. a child process's stderr) line by line on a daemon thread.

    :meth:`wait_for` blocks until a line containing a given text arrives; :attr:`lines` keeps
    every line read so far (for the failure message and later assertions).
    """

    def __init__(self, stream) -> None:
        self.lines: list[str] = []
        self._queue: queue.Queue[str | None] = queue.Queue()
        self._closed = False
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream) -> None:
        for line in stream:
            self._queue.put(line)
        self._queue.put(None)

    def wait_for(self, text: str, timeout: float = TIMEOUT_S) -> str:
        """The first line (read from now on) that contains ``text``; ``AssertionError`` on timeout or end of stream."""
        end = time.monotonic() + timeout
        while not self._closed:
            try:
                line = self._queue.get(timeout=max(0.0, end - time.monotonic()))
            except queue.Empty:
                break
            if line is None:
                self._closed = True
                raise AssertionError(f"the stream ended before a line with {text!r}; it printed: {''.join(self.lines)!r}")
            self.lines.append(line)
            if text in line:
                return line
        raise AssertionError(f"timed out after {timeout:g} s waiting for a line with {text!r}; "
                             f"got: {''.join(self.lines)!r}")

    def read_all(self, timeout: float = TIMEOUT_S) -> str:
        """Every line of the stream, once it has ended; ``AssertionError`` if it does not end in time."""
        self._thread.join(timeout)
        if self._thread.is_alive():
            raise AssertionError(f"the stream did not end within {timeout:g} s")
        while not self._queue.empty():
            line = self._queue.get()
            if line is not None:
                self.lines.append(line)
        return "".join(self.lines)
