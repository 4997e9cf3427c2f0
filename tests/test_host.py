"""engine.host: the command line's processes and the study's workers do not use transparent huge pages
(read back from the kernel's own status of the process)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="prctl is Linux's")

STATUS = "import re; print(re.search(r'THP_enabled:\\s*(\\d)', open('/proc/self/status').read()).group(1))"
# a process inherits the setting (the test process has it when a test ran the command line in it): start from "on"
ALLOWED = "import ctypes; assert ctypes.CDLL(None).prctl(41, 0, 0, 0, 0) == 0"


def _thp_enabled(code: str, **env) -> str:
    out = subprocess.run([sys.executable, "-c", ALLOWED + "\n" + code + "\n" + STATUS], capture_output=True,
                         text=True, check=True, env={**os.environ, **env}).stdout.split()
    return out[-1]


def _has_status_field() -> bool:
    return "THP_enabled" in open("/proc/self/status").read()


@pytest.mark.skipif(not _has_status_field(), reason="this kernel does not report THP_enabled")
def test_avoid_huge_pages_turns_them_off_for_the_process_and_its_children():
    assert _thp_enabled("pass") == "1"
    assert _thp_enabled("from engine.host import avoid_huge_pages; assert avoid_huge_pages()") == "0"
    child = ("from engine.host import avoid_huge_pages; import subprocess, sys; avoid_huge_pages(); "
             "print(subprocess.run([sys.executable, '-c', " + repr(STATUS) + "], capture_output=True, text=True).stdout)")
    assert _thp_enabled(child).strip() == "0"


@pytest.mark.skipif(not _has_status_field(), reason="this kernel does not report THP_enabled")
def test_huge_pages_kept_on_request_and_by_study_workers_turned_off():
    assert _thp_enabled("from engine.host import avoid_huge_pages; assert not avoid_huge_pages()",
                        VBI_HUGE_PAGES="1") == "1"
    assert _thp_enabled("from engine.study_exec import _worker_init; _worker_init()") == "0"
    bad_study = "from explorer.cli import main; assert main(['study', '--paper', '--profiles', '0', '--out', 'x']) == 2"
    assert _thp_enabled(bad_study) == "0"                           # vbi study and vbi sweep opt out
    assert _thp_enabled("from explorer.cli import main; main(['info'])") == "1"    # a crossing keeps them
