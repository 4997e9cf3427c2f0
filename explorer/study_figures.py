"""PNG figures of a study (matplotlib, from the optional ``plots`` extra).

Per bridge: one figure per factor with its mean and its standard deviation over the
profiles versus speed (one line per vehicle and road class), one of the means of the shear
factors next to the supports, and one of the mean x location of the maximum total sagging and
hogging moment versus speed.
"""

from __future__ import annotations

import shutil
import tempfile
import threading
from pathlib import Path

from engine.study_spec import StudyResult
from engine.files import atomic_write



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


def _save(fig, path: Path) -> None:
    atomic_write(path, lambda handle: fig.savefig(handle, format="png", dpi=110))


def write_figures(study: StudyResult, folder: Path) -> list[str]:
    """Draw every figure into ``folder``; returns the paths relative to ``folder.parent``.

    The figures are drawn into a temporary folder beside it, which then replaces ``folder`` whole: an
    interrupted or failed drawing leaves ``folder`` as it was and no partial folder.
    """
    folder = Path(folder)
    temporary = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".part", dir=folder.parent))
    try:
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


def _draw(study: StudyResult, folder: Path, name_shown: str) -> list[str]:
    """Every figure of ``study`` into ``folder``; the paths returned are ``<name_shown>/<file>``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written: list[str] = []
    spec = study.spec
    styles = {c: s for c, s in zip(spec.classes, ["-", "--", ":", "-.", (0, (5, 1)), (0, (1, 3))])}
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colours = {v.name: cycle[i % len(cycle)] for i, v in enumerate(spec.vehicles)}  # colour: vehicle, line: class
    for bridge in spec.bridges:
        sweeps = {(v, c): r for (b, v, c), r in study.sweeps.items() if b == bridge.name}
        names = next(iter(sweeps.values())).factor_names
        for name in names:
            fig, (ax_mean, ax_std) = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True)
            for (v, c), r in sweeps.items():
                label = f"{v}, class {c}"
                ax_mean.plot(r.speeds_kmh, r.mean(name), linestyle=styles[c], color=colours[v], label=label)
                ax_std.plot(r.speeds_kmh, r.std(name), linestyle=styles[c], color=colours[v], label=label)
            ax_mean.set_ylabel(f"{name}: mean")
            ax_std.set_ylabel(f"{name}: std (n−1)")
            ax_std.set_xlabel("speed [km/h]")
            ax_mean.set_title(f"{bridge.name}: {name} over {spec.n_profiles} profiles")
            ax_mean.grid(alpha=0.3)
            ax_std.grid(alpha=0.3)
            ax_mean.legend(fontsize=8)
            written.append(_finish(plt, fig, folder / f"{bridge.name}_{name}.png", name_shown))
        shear_names = next(iter(sweeps.values())).shear_names
        fig = _stacked_means(plt, sweeps, shear_names, [f"{n}: mean" for n in shear_names], styles, colours, 2.2,
                             f"{bridge.name}: shear factors next to the supports over {spec.n_profiles} profiles")
        written.append(_finish(plt, fig, folder / f"{bridge.name}_shear.png", name_shown))
        supports = [sum(bridge.spans[:i]) for i in range(1, len(bridge.spans))]
        kinds = ["sagging", "hogging"] if supports else ["sagging"]  # no hogging region on a single span
        fig = _stacked_means(plt, sweeps, [f"max_{kind}_x" for kind in kinds],
                             [f"x of max total {kind} [m]" for kind in kinds], styles, colours, 3.0,
                             f"{bridge.name}: x of the maximum total moment (mean over profiles)")
        for ax in fig.axes:
            for x in supports:
                ax.axhline(x, color="grey", linewidth=0.8)
            ax.set_ylim(0.0, sum(bridge.spans))
        written.append(_finish(plt, fig, folder / f"{bridge.name}_max_moment_x.png", name_shown))
    return written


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


def _finish(plt, fig, path: Path, name_shown: str) -> str:
    """Lay out, save and close ``fig``; returns its path as the report shows it, ``<name_shown>/<file>``."""
    fig.subplots_adjust(**_margins(fig))
    _save(fig, path)
    plt.close(fig)
    return f"{name_shown}/{path.name}"
