"""A session's run past its interactive budget, computed in a child process that Cancel kills.

:class:`BackgroundRun` starts ``python -m explorer.background_child`` — a fresh interpreter (about 1 s to
import the engine and load the compiled kernel) that runs :func:`explorer.session.simulate` — so the
explorer's process does not compute it: its sessions' callbacks, streams and runs go on beside it,
and :meth:`BackgroundRun.cancel` really stops it (the child is killed; its memory is given back at
once). The settings go to the child on its standard input; the finished run comes back in a temporary
file (``pickle``, in ``/dev/shm`` when there is one) that is removed once read. Progress is the time
elapsed over the run's estimate (the child reports nothing while it computes). Nothing here knows of
viser.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from engine.errors import InputError

GO = b"go\n"        # the line that lets a child start computing (a held child waits for it)


def _folder() -> str:
    """Where finished runs are handed over: ``/dev/shm`` (memory) when it is a writable folder."""
    return "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else tempfile.gettempdir()


class BackgroundRun:
    """One run of ``settings`` (:class:`explorer.session.Settings`) computed in a child process;
    ``estimate_s`` (s) is its estimate, for the progress. States: ``"running"``, then ``"done"``,
    ``"failed"`` (:attr:`message` says why, one line) or ``"cancelled"``. With ``gate`` (a
    :class:`threading.Event`) the child is started but waits until the event is set before it computes
    (tests hold a run in progress with it)."""

    def __init__(self, settings, estimate_s: float, gate: threading.Event | None = None) -> None:
        self.settings = settings
        self.estimate_s = float(estimate_s)
        self.state = "running"
        self.message: str | None = None
        self._lock = threading.Lock()
        fd, self.path = tempfile.mkstemp(prefix="vbi-background-", suffix=".pickle", dir=_folder())
        os.close(fd)
        root = str(Path(__file__).resolve().parent.parent)      # this checkout's engine and explorer
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, *filter(None, [os.environ.get("PYTHONPATH")])])}
        self.started = time.monotonic()
        self.process = subprocess.Popen([sys.executable, "-m", "explorer.background_child", self.path], env=env,
                                        stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.process.stdin.write(pickle.dumps(settings))
        self.process.stdin.flush()
        if gate is None:
            self._go()
        else:
            threading.Thread(target=lambda: (gate.wait(), self._go()), daemon=True, name="vbi-background-gate").start()

    def _go(self) -> None:
        try:
            self.process.stdin.write(GO)
            self.process.stdin.close()
        except (OSError, ValueError):        # killed meanwhile
            pass

    @property
    def elapsed(self) -> float:
        """Seconds since the run started (wall clock)."""
        return time.monotonic() - self.started

    def progress(self) -> float:
        """Percent done, estimated: the time elapsed over the estimate, at most 99 until it has finished."""
        if self.state == "done":
            return 100.0
        return min(99.0, 100.0 * self.elapsed / max(self.estimate_s, 1e-9))

    def wait(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for the child; True once it has ended (done or failed) or was cancelled."""
        if self.state != "running":
            return True
        try:
            code = self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            return False
        with self._lock:
            if self.state == "running":
                self.state, self.message = self._outcome(code)
        return True

    def _outcome(self, code: int) -> tuple[str, str | None]:
        if code == 0 and os.path.getsize(self.path) > 0:
            return "done", None
        message = f"run: the background computation ended without a result (exit status {code})"
        if code == 1:
            try:
                with open(self.path, "rb") as f:
                    message = str(pickle.load(f))
            except Exception:
                pass
        return "failed", message

    def result(self):
        """The finished :class:`engine.scenario.ScenarioRun` (read once; the file is removed);
        :class:`InputError` with the child's message if it failed."""
        try:
            if self.state == "failed":
                raise InputError(self.message)
            if self.state != "done":
                raise InputError(f"run: the background run was {self.state}")
            with open(self.path, "rb") as f:
                return pickle.load(f)
        finally:
            self.close()

    def cancel(self) -> bool:
        """Stop the run: kill the child and remove its file. False if it had already ended or was cancelled."""
        with self._lock:
            if self.state != "running":
                return False
            self.state = "cancelled"
        self.process.kill()
        self.process.wait()
        self.close()
        return True

    def close(self) -> None:
        """Remove the hand-over file (idempotent)."""
        try:
            os.remove(self.path)
        except FileNotFoundError:
            pass
        if self.process.stdin is not None and self.state != "running":
            try:
                self.process.stdin.close()
            except OSError:
                pass
