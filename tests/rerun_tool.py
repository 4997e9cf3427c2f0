"""The ``rerun`` command-line program for tests: run it with a throw-away home folder and no analytics,
in its own process group (it starts a child process), and end the whole group."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

RERUN = Path(sys.executable).with_name("rerun")


def rerun_cli(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    """``rerun ARGS…`` with ``HOME`` and the XDG folders under ``tmp_path``; at most 120 s."""
    home = tmp_path / "home"
    home.mkdir(exist_ok=True)
    env = dict(os.environ, HOME=str(home), RERUN="off", XDG_CONFIG_HOME=str(home / ".config"),
               XDG_DATA_HOME=str(home / ".local"), XDG_CACHE_HOME=str(home / ".cache"))
    process = subprocess.Popen([str(RERUN), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env=env, start_new_session=True)
    try:
        out, err = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    return subprocess.CompletedProcess(process.args, process.returncode, out, err)
