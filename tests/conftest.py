"""Test-session settings shared by every test module."""

import os

# As `vbi` does (explorer/cli.py): the engine's many small matrices run ~2x slower on a
# multi-threaded BLAS. Must be set before numpy is first imported.
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")
