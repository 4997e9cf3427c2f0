"""Settings of the processes that run the engine on this host: transparent huge pages.

Linux may back large arrays with transparent huge pages (2 MiB). On a virtual machine whose
memory the host only backs when first touched, such a page can cost far more than it saves: on
the 2-core VM the README's figures come from, a fresh 13.6 MB array took 43–195 ms to fill with
huge pages and 4.4–7.4 ms without (measured in one process holding 40 of them). A study's
worker grows by a few hundred MB of roads and buffers, so ``vbi study`` and ``vbi sweep`` and
the study's worker processes opt out (:func:`avoid_huge_pages`; ``VBI_HUGE_PAGES=1`` keeps
them). A single crossing, which reuses its memory, keeps them (measured interleaved in one
process: 1–2 % faster with them).
"""

from __future__ import annotations

import ctypes
import os
import sys

PR_SET_THP_DISABLE = 41           # linux/prctl.h
HUGE_PAGES_VARIABLE = "VBI_HUGE_PAGES"


def avoid_huge_pages() -> bool:
    """Opt this process, and the processes it starts afterwards, out of transparent huge pages
    (``prctl(PR_SET_THP_DISABLE)``), unless the environment sets ``VBI_HUGE_PAGES=1``.

    Returns whether the setting was applied (False off Linux, where there is nothing to do, or
    if the kernel refuses it). Changes no number: only how the memory is paged.
    """
    if os.environ.get(HUGE_PAGES_VARIABLE, "").strip() == "1" or not sys.platform.startswith("linux"):
        return False
    try:
        return ctypes.CDLL(None, use_errno=True).prctl(PR_SET_THP_DISABLE, 1, 0, 0, 0) == 0
    except (OSError, AttributeError):   # pragma: no cover - no prctl in this C library
        return False
