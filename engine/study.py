"""Speed sweeps: the same random road profiles crossed at a series of speeds.

:func:`sweep` runs one (bridge, vehicle, road class) over a list of speeds with
``n_profiles`` profiles that depend only on ``(seed, profile index)``, so profile
``k`` is the same road at every speed and in every batch. :class:`SweepResult`
holds every factor of SPEC §5 per speed and profile, with their means, standard
deviations and critical speeds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .bridge import Bridge
from .errors import InputError, check_finite_result
from .integrators import WILSON_THETA
from .scenario import KMH, RoadSpec, Scenario, run_scenario
from .vehicle import Vehicle

STD_DDOF = 1  # standard deviations over profiles are sample standard deviations (n - 1)


@dataclass(frozen=True)
class Critical:
    """The speed at which a factor's mean over profiles is highest.

    ``speed_kmh`` (km/h), ``index`` into the sweep's speeds, ``mean`` and ``std`` of the
    factor there, and ``worst_profile``: the profile index with the largest value at that speed.
    """

    speed_kmh: float
    index: int
    mean: float
    std: float
    worst_profile: int


@dataclass
class SweepResult:
    """Factors of one (bridge, vehicle, road class) over speeds and profiles.

    Attributes
    ----------
    bridge, vehicle : the bridge and vehicle descriptions crossed.
    roughness : ISO 8608 class name (``"smooth"``, ``"A"`` .. ``"E"``).
    seed : random seed; profile ``k`` is drawn from ``(seed, k)``.
    n_profiles : number of profiles (indices ``0 .. n_profiles - 1``).
    speeds_kmh : (n_speeds,) speeds in km/h.
    values : factor name → (n_speeds, n_profiles) factor (dimensionless), in report order.
    max_sagging_x, max_hogging_x : (n_speeds, n_profiles) x (m from the bridge's left end) of the
        largest total sagging / hogging moment of each crossing.
    approach, dt, integrator, theta : the settings every crossing used (m, s, name, θ).
    elapsed_s : wall time of the whole sweep (s).
    """

    bridge: Bridge
    vehicle: Vehicle
    roughness: str
    seed: int
    n_profiles: int
    speeds_kmh: np.ndarray
    values: dict[str, np.ndarray]
    max_sagging_x: np.ndarray
    max_hogging_x: np.ndarray
    approach: float = 100.0
    dt: float = 0.002
    integrator: str = "wilson"
    theta: float = WILSON_THETA
    elapsed_s: float = 0.0
    meta: dict = field(default_factory=dict)

    @property
    def factor_names(self) -> list[str]:
        return list(self.values)

    def mean(self, name: str) -> np.ndarray:
        """(n_speeds,) mean of factor ``name`` over the profiles."""
        return self.values[name].mean(axis=1)

    def std(self, name: str) -> np.ndarray:
        """(n_speeds,) sample standard deviation (ddof = :data:`STD_DDOF`) over the profiles (0 for one profile)."""
        if self.n_profiles <= STD_DDOF:
            return np.zeros(len(self.speeds_kmh))
        return self.values[name].std(axis=1, ddof=STD_DDOF)

    def critical(self, name: str) -> Critical:
        """The speed of the highest mean of factor ``name`` (first one on ties)."""
        mean, std = self.mean(name), self.std(name)
        i = int(np.argmax(mean))
        return Critical(float(self.speeds_kmh[i]), i, float(mean[i]), float(std[i]),
                        int(np.argmax(self.values[name][i])))

    def scenario(self, speed_kmh: float) -> Scenario:
        """The :class:`Scenario` of this sweep at ``speed_kmh`` (run profile k with ``first_profile=k``)."""
        return Scenario(bridge=self.bridge, vehicle=self.vehicle, speed=speed_kmh * KMH,
                        road=RoadSpec(roughness=self.roughness, seed=self.seed), approach=self.approach,
                        integrator=self.integrator, dt=self.dt, theta=self.theta)


def speed_range(text: str) -> np.ndarray:
    """Speeds (km/h) from ``"start:stop:step"``: start, start + step, … up to stop, stop always included.

    A single number gives one speed. Raises :class:`InputError` naming ``speeds``.
    """
    parts = text.split(":")
    try:
        numbers = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"speeds: expected START:STOP:STEP in km/h, got {text!r}") from None
    if len(numbers) == 1:
        numbers = [numbers[0], numbers[0], 1.0]
    if len(numbers) != 3 or not all(np.isfinite(numbers)):
        raise InputError(f"speeds: expected START:STOP:STEP in km/h, got {text!r}")
    start, stop, step = numbers
    if start <= 0 or stop < start or step <= 0:
        raise InputError(f"speeds: need 0 < START <= STOP and STEP > 0, got {text!r}")
    count = int(np.floor((stop - start) / step + 1e-9)) + 1
    speeds = start + step * np.arange(count)
    if stop - speeds[-1] > 1e-9 * max(1.0, stop):
        speeds = np.append(speeds, stop)
    return np.round(speeds, 10)


def sweep(bridge: Bridge, vehicle: Vehicle, roughness: str, speeds_kmh, n_profiles: int = 100,
          seed: int = 1, approach: float = 100.0, dt: float = 0.002, integrator: str = "wilson",
          theta: float = WILSON_THETA) -> SweepResult:
    """Cross ``n_profiles`` random profiles of class ``roughness`` at every speed (km/h).

    Every speed is one batch of all the profiles, so the numbers do not depend on how the
    speeds are later distributed over workers.
    """
    start = time.perf_counter()
    speeds = np.asarray(speeds_kmh, dtype=float).reshape(-1)
    if len(speeds) == 0:
        raise InputError("speeds: no speed given")
    if isinstance(n_profiles, bool) or not isinstance(n_profiles, (int, np.integer)) or n_profiles < 1:
        raise InputError(f"profiles: must be an integer >= 1, got {n_profiles!r}")
    rows = [sweep_speed(bridge, vehicle, roughness, float(v), n_profiles, seed, approach, dt, integrator, theta)
            for v in speeds]
    result = combine(bridge, vehicle, roughness, seed, n_profiles, speeds, rows, approach, dt, integrator, theta)
    result.elapsed_s = time.perf_counter() - start
    return result


def sweep_speed(bridge: Bridge, vehicle: Vehicle, roughness: str, speed_kmh: float, n_profiles: int,
                seed: int = 1, approach: float = 100.0, dt: float = 0.002, integrator: str = "wilson",
                theta: float = WILSON_THETA) -> dict[str, np.ndarray]:
    """One work unit: all ``n_profiles`` profiles at one speed (km/h).

    Returns factor name → (n_profiles,) plus ``"max_sagging_x"`` and ``"max_hogging_x"`` (m).
    """
    scenario = Scenario(bridge=bridge, vehicle=vehicle, speed=speed_kmh * KMH,
                        road=RoadSpec(roughness=roughness, seed=seed), approach=approach,
                        integrator=integrator, dt=dt, theta=theta)
    run = run_scenario(scenario, n_profiles=n_profiles, histories=False)
    row = dict(run.factors.values)
    row["max_sagging_x"] = run.factors.max_total_sagging_x
    row["max_hogging_x"] = run.factors.max_total_hogging_x
    return row


def combine(bridge: Bridge, vehicle: Vehicle, roughness: str, seed: int, n_profiles: int, speeds_kmh,
            rows: list[dict[str, np.ndarray]], approach: float = 100.0, dt: float = 0.002,
            integrator: str = "wilson", theta: float = WILSON_THETA) -> SweepResult:
    """Assemble per-speed work-unit results (from :func:`sweep_speed`) into a :class:`SweepResult`."""
    names = [n for n in rows[0] if n not in ("max_sagging_x", "max_hogging_x")]
    values = {n: np.stack([r[n] for r in rows]) for n in names}
    check_finite_result("sweep", *values.values())
    return SweepResult(bridge=bridge, vehicle=vehicle, roughness=roughness, seed=seed, n_profiles=n_profiles,
                       speeds_kmh=np.asarray(speeds_kmh, dtype=float), values=values,
                       max_sagging_x=np.stack([r["max_sagging_x"] for r in rows]),
                       max_hogging_x=np.stack([r["max_hogging_x"] for r in rows]),
                       approach=approach, dt=dt, integrator=integrator, theta=theta)
