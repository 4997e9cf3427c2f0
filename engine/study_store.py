"""Resume store: finished work units of a sweep or study, one ``.npz`` file each.

A unit's file is ``<bridge>_<vehicle>_<classes>_<speed>kmh_<digest>.npz`` where ``digest``
hashes every input of the unit (its scenario — bridge and vehicle parameters, speed, seed, approach,
time step, integrator, modes, contact — the classes and the profile count), so a changed setting never reuses a stale
file. A file holds the unit's results as one array ``values`` (n_results, n_profiles), their names
``__names__`` in its row order, the settings as JSON and a SHA-256 digest of the settings and of
every result (name, dtype, shape, bytes); on load a file that is unreadable, truncated, of
another dtype or shape, or whose digest does not match is *corrupt*: it is listed in
:attr:`UnitStore.corrupt` and the unit is computed again (and its file replaced). Files are
written to a temporary name in the same folder and renamed when complete (:func:`engine.files.atomic_write`),
so an interrupted run never leaves a half-written unit.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

import numpy as np

from .files import atomic_write

SETTINGS_KEY = "__settings__"
DIGEST_KEY = "__digest__"
NAMES_KEY = "__names__"
VALUES_KEY = "values"     # four members, not one per result: a zip member costs more to write than its numbers


def content_digest(settings_json: str, arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 (hex) of a unit's settings and of every array's name, dtype, shape and bytes."""
    digest = hashlib.sha256(settings_json.encode())
    for name in sorted(arrays):
        array = np.ascontiguousarray(arrays[name])
        digest.update(f"{name}|{array.dtype.str}|{array.shape}|".encode())
        digest.update(array.tobytes())
    return digest.hexdigest()


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.+-]+", "-", text).strip("-") or "x"


class UnitStore:
    """A folder of finished work units (created on first save)."""

    def __init__(self, folder: str | os.PathLike) -> None:
        self.folder = Path(folder)
        self.corrupt: list[Path] = []      # files found corrupt by :meth:`load` (then recomputed)

    def path(self, unit) -> Path:
        """The file of ``unit`` (a :class:`~engine.study.WorkUnit`)."""
        name = f"{_slug(unit.bridge.name)}_{_slug(unit.vehicle.name)}_{'+'.join(unit.classes)}_" \
               f"{unit.speed_kmh:09.4f}kmh_{unit.digest}.npz"
        return self.folder / name

    def save(self, unit, row: dict[str, np.ndarray]) -> Path:
        """Save the results ``row`` of ``unit`` atomically, with its settings and content digest."""
        self.folder.mkdir(parents=True, exist_ok=True)
        arrays = {name: np.asarray(value, dtype=float) for name, value in row.items()}
        settings = unit.settings_json
        stored = {VALUES_KEY: np.stack(list(arrays.values())), NAMES_KEY: np.array(list(arrays)),
                  SETTINGS_KEY: np.array(settings), DIGEST_KEY: np.array(content_digest(settings, arrays))}
        return atomic_write(self.path(unit), lambda handle: np.savez(handle, **stored))

    def load(self, unit) -> dict[str, np.ndarray] | None:
        """The saved results of ``unit``, or ``None`` if it has no file or its file is corrupt (then the
        file is added to :attr:`corrupt`): unreadable, truncated, saved with other settings, of another
        dtype or shape, or not matching its digest."""
        path = self.path(unit)
        if not path.exists():
            return None
        row = self._read(path, unit)
        if row is None:
            self.corrupt.append(path)
        return row

    @staticmethod
    def _read(path: Path, unit) -> dict[str, np.ndarray] | None:
        settings = unit.settings_json
        try:
            with np.load(path, allow_pickle=False) as data:
                if str(data[SETTINGS_KEY]) != settings:
                    return None
                digest = str(data[DIGEST_KEY])
                if NAMES_KEY in data.files:
                    names, values = [str(name) for name in data[NAMES_KEY]], data[VALUES_KEY]
                    if values.ndim != 2 or len(values) != len(names):
                        return None
                    row = dict(zip(names, values))
                else:                  # a store written before the results were one array: one member each
                    row = {name: data[name] for name in data.files if name not in (SETTINGS_KEY, DIGEST_KEY)}
        except Exception:          # any unreadable file (bad zip, truncated, empty, not an npz) is corrupt
            return None
        if not row or any(v.dtype != np.float64 or v.shape != (unit.n_profiles,) for v in row.values()):
            return None
        return row if content_digest(settings, row) == digest else None

    def count(self) -> int:
        """Number of unit files in the folder."""
        return len(list(self.folder.glob("*.npz"))) if self.folder.is_dir() else 0
