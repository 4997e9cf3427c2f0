"""PNG figures of a study (matplotlib, from the optional ``plots`` extra).

Per bridge: one figure per factor with its mean and its standard deviation over the
profiles versus speed (one line per vehicle and road class), one of the means of the shear
factors next to the supports, and one of the mean x location of the maximum total sagging and
hogging moment versus speed. With two cores a forked helper draws every other figure
(:func:`_draw`): the same PNG bytes as drawn in one process.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import threading
from functools import partial
from pathlib import Path
from typing import Callable

from engine.study_spec import StudyResult
from engine.files import atomic_write, plain_mode



def _margins(fig) -> dict:
    height = fig.get_figheight()  # inches: fixed room for the title and the x label (no tight_layout pass)
    return {"left": 0.12, "right": 0.97, "top": 1 - 0.4 / height, "bottom": 0.55 / height, "hspace": 0.08}

MISSING_NOTE = ("Figures were not drawn: matplotlib is not installed. Install the `plots` extra "
                "(`pip install 'vbi-explorer[plots]'`, or `pip install -e '.[plots]'` in a clone) and run the "
                "same command again with `--resume`: the saved work units are reused, only the report and "
                "figures are redone.")


def have_matplotlib() -> bool:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


class LoadWhileComputing:
    """A study's progress callback that, once the first unit has finished (the workers are running by
    then), imports matplotlib in a background thread of this otherwise idle process, so that drawing the figures at the end does not wait for the import
    (about 0.6 s). Passes every call on to ``bar`` (the progress protocol of
    :func:`engine.study_exec.execute`), if given."""

    def __init__(self, bar=None) -> None:
        self.bar = bar
        self.loader: threading.Thread | None = None

    def start(self, units, done) -> None:
        if hasattr(self.bar, "start"):
            self.bar.start(units, done)

    def __call__(self, unit, n_done: int, n_total: int) -> None:
        if self.loader is None and have_matplotlib():
            self.loader = threading.Thread(target=_import_pyplot, name="load-matplotlib", daemon=True)
            self.loader.start()
        if self.bar is not None:
            self.bar(unit, n_done, n_total)

    def close(self) -> None:
        if hasattr(self.bar, "close"):
            self.bar.close()


def _import_pyplot() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401


PNG_COMPRESS_LEVEL = 1   # zlib's fastest: a third of a figure's time less than matplotlib's 6, files about 15 % larger


def _save(fig, path: Path) -> None:
    atomic_write(path, lambda handle: fig.savefig(handle, format="png", dpi=110,
                                                  pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL}))


def write_figures(study: StudyResult, folder: Path) -> list[str]:
    """Draw every figure into ``folder``; returns the paths relative to ``folder.parent``.

    The figures are drawn into a temporary folder beside it, which then replaces ``folder`` whole: an
    interrupted or failed drawing leaves ``folder`` as it was and no partial folder.
    """
    folder = Path(folder)
    temporary = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".part", dir=folder.parent))
    try:
        os.chmod(temporary, plain_mode(folder, 0o777))          # mkdtemp's folder is private (0700)
        written = _draw(study, temporary, folder.name)
        if folder.exists():
            previous = temporary.with_name(f"{temporary.name}.previous")
            folder.rename(previous)
            temporary.rename(folder)
            shutil.rmtree(previous)
        else:
            temporary.rename(folder)
    except BaseException:
        shutil.rmtree(temporary, ignore_errors=True)
        raise
    return written


HELPER_TIMEOUT = 120.0   # s: a helper that has not drawn its figures by then is stopped, and they are drawn here


def _draw(study: StudyResult, folder: Path, name_shown: str) -> list[str]:
    """Every figure of ``study`` into ``folder``; the paths returned are ``<name_shown>/<file>``.

    With a second core (Linux), a forked copy of this process draws every other figure meanwhile
    (measured on 2 cores: the paper study's 12 figures in about half the 1.6 s); if it fails or
    hangs, its figures are drawn here after all.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    jobs = _figure_jobs(study, plt)
    helper = _start_helper(plt, jobs[1::2], folder) if len(jobs) > 1 and _can_fork() else None
    try:
        for name, make in jobs[0::2] if helper is not None else jobs:
            _finish(plt, make(), folder / name)
        if helper is not None:
            helper.join(HELPER_TIMEOUT)
            if helper.is_alive():               # hung: stopped before its figures are drawn here
                helper.terminate()
                helper.join()
            if helper.exitcode != 0:
                for name, make in jobs[1::2]:
                    for stray in folder.glob(f".{name}.*.tmp"):      # a stopped helper's half-written file
                        stray.unlink(missing_ok=True)
                    _finish(plt, make(), folder / name)
    finally:
        if helper is not None and helper.is_alive():
            helper.terminate()
            helper.join()
    return [f"{name_shown}/{name}" for name, _ in jobs]


def _can_fork() -> bool:
    from engine.study_exec import available_cores

    return sys.platform.startswith("linux") and available_cores() > 1


def _start_helper(plt, jobs: list, folder: Path):
    """A forked process that draws ``jobs`` into ``folder`` (exit status 0 when all are saved)."""
    import multiprocessing

    helper = multiprocessing.get_context("fork").Process(target=_helper_main, args=(plt, jobs, folder),
                                                         name="draw-figures", daemon=True)
    helper.start()
    return helper


def _helper_main(plt, jobs: list, folder: Path) -> None:
    """The helper's whole life: its figures, then exit status 0, or 1 without a word (this process draws them)."""
    try:
        _draw_jobs(plt, jobs, folder)
    except BaseException:
        os._exit(1)
    os._exit(0)


def _draw_jobs(plt, jobs: list, folder: Path) -> None:
    for name, make in jobs:
        _finish(plt, make(), folder / name)


def _figure_jobs(study: StudyResult, plt) -> list[tuple[str, Callable]]:
    """(file name, function drawing the figure) of every figure of ``study``, in the report's order."""
    spec = study.spec
    styles = {c: s for c, s in zip(spec.classes, ["-", "--", ":", "-.", (0, (5, 1)), (0, (1, 3))])}
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colours = {v.name: cycle[i % len(cycle)] for i, v in enumerate(spec.vehicles)}  # colour: vehicle, line: class
    jobs: list[tuple[str, Callable]] = []
    for bridge in spec.bridges:
        sweeps = {(v, c): r for (b, v, c), r in study.sweeps.items() if b == bridge.name}
        first = next(iter(sweeps.values()))
        for name in first.factor_names:
            jobs.append((f"{bridge.name}_{name}.png",
                         partial(_factor_figure, plt, sweeps, name, styles, colours, bridge.name, spec.n_profiles)))
        shear_names = first.shear_names
        jobs.append((f"{bridge.name}_shear.png",
                     partial(_stacked_means, plt, sweeps, shear_names, [f"{n}: mean" for n in shear_names], styles,
                             colours, 2.2,
                             f"{bridge.name}: shear factors next to the supports over {spec.n_profiles} profiles")))
        jobs.append((f"{bridge.name}_max_moment_x.png", partial(_location_figure, plt, sweeps, bridge, styles, colours)))
    return jobs


def _factor_figure(plt, sweeps: dict, name: str, styles: dict, colours: dict, bridge_name: str, n_profiles: int):
    """A factor's mean and standard deviation over the profiles versus speed, one line per (vehicle, class)."""
    fig, (ax_mean, ax_std) = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True)
    for (v, c), r in sweeps.items():
        label = f"{v}, class {c}"
        ax_mean.plot(r.speeds_kmh, r.mean(name), linestyle=styles[c], color=colours[v], label=label)
        ax_std.plot(r.speeds_kmh, r.std(name), linestyle=styles[c], color=colours[v], label=label)
    ax_mean.set_ylabel(f"{name}: mean")
    ax_std.set_ylabel(f"{name}: std (n−1)")
    ax_std.set_xlabel("speed [km/h]")
    ax_mean.set_title(f"{bridge_name}: {name} over {n_profiles} profiles")
    ax_mean.grid(alpha=0.3)
    ax_std.grid(alpha=0.3)
    ax_mean.legend(fontsize=8)
    return fig


def _location_figure(plt, sweeps: dict, bridge, styles: dict, colours: dict):
    """The mean x of the maximum total sagging (and hogging) moment versus speed, the supports marked."""
    supports = [sum(bridge.spans[:i]) for i in range(1, len(bridge.spans))]
    kinds = ["sagging", "hogging"] if supports else ["sagging"]  # no hogging region on a single span
    fig = _stacked_means(plt, sweeps, [f"max_{kind}_x" for kind in kinds],
                         [f"x of max total {kind} [m]" for kind in kinds], styles, colours, 3.0,
                         f"{bridge.name}: x of the maximum total moment (mean over profiles)")
    for ax in fig.axes:
        for x in supports:
            ax.axhline(x, color="grey", linewidth=0.8)
        ax.set_ylim(0.0, sum(bridge.spans))
    return fig


def _stacked_means(plt, sweeps: dict, quantities: list[str], labels: list[str], styles: dict, colours: dict,
                   height: float, title: str):
    """One subplot per quantity (a factor, shear factor or location of a :class:`~engine.study.SweepResult`)
    with its mean over the profiles versus speed, one line per (vehicle, class) of ``sweeps``."""
    fig, axes = plt.subplots(len(quantities), 1, figsize=(7.5, height * len(quantities) + 0.6), sharex=True,
                             squeeze=False)
    axes = axes[:, 0]
    for (v, c), r in sweeps.items():
        for ax, quantity in zip(axes, quantities):
            ax.plot(r.speeds_kmh, r.mean(quantity), linestyle=styles[c], color=colours[v], label=f"{v}, class {c}")
    for ax, label in zip(axes, labels):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_title(title)
    axes[-1].set_xlabel("speed [km/h]")
    axes[0].legend(fontsize=8)
    return fig


def _finish(plt, fig, path: Path) -> None:
    """Lay out, save and close ``fig``."""
    fig.subplots_adjust(**_margins(fig))
    _save(fig, path)
    plt.close(fig)
