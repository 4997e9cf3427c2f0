"""``vbi`` with one change, for the interruption tests: after the first work unit is saved it
prints :data:`MARKER` on stderr and waits for a signal.

The test sends SIGINT only once it has read that line, so the study is always interrupted
part-way, however fast or busy the machine is. Everything else — the study, the store, the
handling of Ctrl-C — is the real code.

    python tests/interruptible_cli.py study --config ... --out ...
"""

from __future__ import annotations

import signal
import sys

MARKER = "vbi-test: first unit saved, waiting for a signal"


def main() -> int:
    from engine import study_store
    from explorer.cli import main as vbi_main

    save = study_store.UnitStore.save

    def save_then_wait(self, unit, row):
        save(self, unit, row)
        print(MARKER, file=sys.stderr, flush=True)
        while True:          # until the test's SIGINT raises KeyboardInterrupt here
            signal.pause()

    study_store.UnitStore.save = save_then_wait
    # Ctrl-C raises KeyboardInterrupt even if this process inherited SIGINT ignored (a background job of a
    # non-interactive shell does): the test's signal must not depend on how the test run was started
    signal.signal(signal.SIGINT, signal.default_int_handler)
    return vbi_main(sys.argv[1:])


if __name__ == "__main__":   # not in the spawned workers, which import this file as __mp_main__
    sys.exit(main())
