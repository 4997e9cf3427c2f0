"""Local workers get shares of the work units (engine.study_exec.assign_units): the units of one
(bridge, vehicle) pair go to one worker, so that each builds only its pairs' models and roads, and a
worker whose share runs out takes the cheapest units left in the largest other share."""

from __future__ import annotations

from concurrent.futures import Future
from dataclasses import dataclass

import numpy as np
import pytest

from engine import study_exec
from engine.study_spec import paper_study


@dataclass(frozen=True)
class Unit:
    name: str
    cost: float
    affinity: str


def _units(costs: dict[str, list[float]]) -> list[Unit]:
    return [Unit(f"{pair}{k}", cost, pair) for pair, values in costs.items() for k, cost in enumerate(values)]


def test_a_pair_goes_to_one_worker_largest_pairs_first_to_the_least_loaded_each_share_most_expensive_first():
    units = _units({"a": [5, 9, 1], "b": [4, 4], "c": [3, 2], "d": [1]})     # totals 15, 8, 5, 1
    shares = study_exec.assign_units(units, list(range(len(units))), 2)
    named = [[units[i].name for i in share] for share in shares]
    assert named == [["a1", "a0", "a2"], ["b0", "b1", "c0", "c1", "d0"]]      # 15 | 8 + 5 + 1
    assert sorted(i for share in shares for i in share) == list(range(len(units)))
    one = study_exec.assign_units(units, [0, 3, 5], 3)                       # only the units to do
    assert sorted(i for share in one for i in share) == [0, 3, 5] and all(len(share) == 1 for share in one)


def test_the_paper_study_gives_each_of_two_workers_two_pairs_of_nearly_equal_cost():
    units = paper_study().units()
    shares = study_exec.assign_units(units, list(range(len(units))), 2)
    pairs = [{(units[i].bridge.name, units[i].vehicle.name) for i in share} for share in shares]
    assert not pairs[0] & pairs[1] and len(pairs[0] | pairs[1]) == 4           # each pair in one share
    costs = [sum(units[i].cost for i in share) for share in shares]
    assert max(costs) / sum(costs) < 0.6


class _Inline:
    """A stand-in for a single-process pool: runs a unit when it is submitted, and records it."""

    def __init__(self, lane: int, log: list) -> None:
        self.lane, self.log = lane, log

    def submit(self, run, unit) -> Future:
        self.log.append((self.lane, unit.name))
        future = Future()
        future.set_result(run(unit))
        return future

    def shutdown(self, wait=True, cancel_futures=False) -> None:
        pass


def _row(unit: Unit) -> dict:
    return {"cost": np.array([unit.cost])}


def test_a_worker_whose_share_runs_out_takes_the_cheapest_units_of_the_largest_other_share(monkeypatch):
    log: list = []
    monkeypatch.setattr(study_exec, "_pool", lambda workers: [_Inline(k, log) for k in range(workers)])
    units = _units({"a": [9, 8, 7, 6, 5, 4], "b": [3, 2]})              # shares: a (39) | b (5)
    results = study_exec.execute(units, _row, workers=2)
    assert [r["cost"][0] for r in results] == [u.cost for u in units]
    lane_of = {name: lane for lane, name in log}
    assert sorted(lane_of) == sorted(u.name for u in units) and len(log) == len(units)   # each unit once
    assert lane_of["b0"] == lane_of["b1"] == 1 and lane_of["a0"] == 0
    taken = [name for lane, name in log if lane == 1 and name.startswith("a")]
    assert taken and taken == ["a5", "a4", "a3"][:len(taken)]               # the cheapest of a's share, cheapest first


@pytest.mark.parametrize("workers", [1, 3])
def test_every_unit_runs_once_whatever_the_number_of_workers(monkeypatch, workers):
    log: list = []
    monkeypatch.setattr(study_exec, "_pool", lambda n: [_Inline(k, log) for k in range(n)])
    units = _units({"a": [5, 9, 1], "b": [4, 4], "c": [3, 2], "d": [1]})
    results = study_exec.execute(units, _row, workers=workers)
    assert [r["cost"][0] for r in results] == [u.cost for u in units]
    assert len(log) == (0 if workers == 1 else len(units))
