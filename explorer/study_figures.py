"""PNG figures of a study (matplotlib, from the optional ``plots`` extra).

Per bridge: one figure per factor with its mean and its standard deviation over the
profiles versus speed (one line per vehicle and road class), and one figure of the mean
x location of the maximum total sagging and hogging moment versus speed.
"""

from __future__ import annotations

from pathlib import Path

from engine.study import StudyResult
from engine.study_store import atomic_write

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


def _save(fig, path: Path) -> None:
    atomic_write(path, lambda handle: fig.savefig(handle, format="png", dpi=110))


def write_figures(study: StudyResult, folder: Path) -> list[str]:
    """Draw every figure into ``folder``; returns the paths relative to ``folder.parent``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    written: list[str] = []
    spec = study.spec
    styles = {c: s for c, s in zip(spec.classes, ["-", "--", ":", "-.", (0, (5, 1)), (0, (1, 3))])}
    for bridge in spec.bridges:
        sweeps = {(v, c): r for (b, v, c), r in study.sweeps.items() if b == bridge.name}
        names = next(iter(sweeps.values())).factor_names
        for name in names:
            fig, (ax_mean, ax_std) = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True)
            for (v, c), r in sweeps.items():
                label = f"{v}, class {c}"
                ax_mean.plot(r.speeds_kmh, r.mean(name), linestyle=styles[c], label=label)
                ax_std.plot(r.speeds_kmh, r.std(name), linestyle=styles[c], label=label)
            ax_mean.set_ylabel(f"{name}: mean")
            ax_std.set_ylabel(f"{name}: std (n−1)")
            ax_std.set_xlabel("speed [km/h]")
            ax_mean.set_title(f"{bridge.name}: {name} over {spec.n_profiles} profiles")
            ax_mean.grid(alpha=0.3)
            ax_std.grid(alpha=0.3)
            ax_mean.legend(fontsize=8)
            fig.tight_layout()
            path = folder / f"{bridge.name}_{name}.png"
            _save(fig, path)
            plt.close(fig)
            written.append(f"{folder.name}/{path.name}")
        fig, (ax_sag, ax_hog) = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True)
        supports = [sum(bridge.spans[:i]) for i in range(1, len(bridge.spans))]
        for (v, c), r in sweeps.items():
            label = f"{v}, class {c}"
            ax_sag.plot(r.speeds_kmh, r.mean("max_sagging_x"), linestyle=styles[c], label=label)
            ax_hog.plot(r.speeds_kmh, r.mean("max_hogging_x"), linestyle=styles[c], label=label)
        for ax, kind in ((ax_sag, "sagging"), (ax_hog, "hogging")):
            for x in supports:
                ax.axhline(x, color="grey", linewidth=0.8)
            ax.set_ylim(0.0, sum(bridge.spans))
            ax.set_ylabel(f"x of max total {kind} [m]")
            ax.grid(alpha=0.3)
        ax_sag.set_title(f"{bridge.name}: location of the maximum total moment (mean over profiles)")
        ax_hog.set_xlabel("speed [km/h]")
        ax_sag.legend(fontsize=8)
        fig.tight_layout()
        path = folder / f"{bridge.name}_max_moment_x.png"
        _save(fig, path)
        plt.close(fig)
        written.append(f"{folder.name}/{path.name}")
    return written
