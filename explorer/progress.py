"""The command line's progress bar for sweeps and studies (the engine takes any callable and prints nothing)."""

from __future__ import annotations

import sys


class ProgressBar:
    """A tqdm bar on stderr counting simulations: ``simulations 59700/82400  72%|███  | 0:21 elapsed, about
    0:08 left`` — the count and the percentage are both simulations; only the estimate of the time left
    weights each unit by its cost (steps × profiles), since the slowest units run first.

    The engine's progress protocol (:func:`engine.study_exec.execute`): ``start(units, done)`` once,
    then ``bar(unit, n_done, n_total)`` after every unit, ``close()`` at the end.
    """

    def start(self, units, done: list[bool]) -> None:
        from tqdm import tqdm

        self.total_sims = sum(u.n_simulations for u in units)
        self.total_cost = sum(u.cost for u in units) or 1.0
        self.cost_done = sum(u.cost for u, d in zip(units, done) if d)
        self.cost_at_start = self.cost_done
        self.bar = tqdm(total=self.total_sims, initial=sum(u.n_simulations for u, d in zip(units, done) if d),
                        file=sys.stderr, dynamic_ncols=True, desc="", mininterval=0, miniters=1,
                        bar_format="simulations {n}/{total} {percentage:3.0f}%|{bar}| {elapsed} elapsed{desc}")

    def __call__(self, unit, n_done: int, n_total: int) -> None:
        self.cost_done += unit.cost
        computed = self.cost_done - self.cost_at_start
        elapsed = self.bar.format_dict["elapsed"]
        if computed > 0 and elapsed > 0:
            left = (self.total_cost - self.cost_done) * elapsed / computed
            self.bar.set_description_str(f", about {self.bar.format_interval(left)} left", refresh=False)
        self.bar.update(unit.n_simulations)

    def close(self) -> None:
        if hasattr(self, "bar"):
            self.bar.close()
