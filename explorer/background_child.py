"""The child process of :class:`explorer.background.BackgroundRun` (``python -m explorer.background_child PATH``):
it reads the settings and the go line from standard input, simulates and hands the run over in ``PATH``."""

from __future__ import annotations

import pickle
import sys

from engine.errors import InputError

from .background import GO
from .session import simulate


def _child(path: str) -> int:
    """The child: read the settings and the go line from standard input, simulate and write the run to
    ``path`` (exit status 0); a failure writes its one-line message there instead (exit status 1)."""
    stdin = sys.stdin.buffer
    settings = pickle.load(stdin)
    if stdin.readline() != GO:          # the parent went away (or cancelled) before the start
        return 2
    message = None
    try:
        run = simulate(settings)
    except (InputError, FloatingPointError) as exc:
        message = str(exc)
    except MemoryError:
        message = "run: the background computation ran out of memory"
    except Exception as exc:  # one line for the panel, never a traceback in the server's log
        message = f"run: the background computation failed ({type(exc).__name__}: {exc})"[:300]
    with open(path, "wb") as f:
        pickle.dump(run if message is None else message, f, protocol=pickle.HIGHEST_PROTOCOL)
    return 0 if message is None else 1


if __name__ == "__main__":
    sys.exit(_child(sys.argv[1]))
