"""Rerun recordings (.rrd) of speed sweeps and studies, and of the critical crossings of a sweep.

:func:`log_sweep` / :func:`log_sweeps` are pure logging functions; :func:`save_sweep_recording` and
:func:`record_critical` write complete files with their default blueprint
(:func:`explorer.blueprints.sweep_blueprint`; the critical crossings open as single runs,
:func:`explorer.recording.save_run_recording`). Nothing is simulated here: the crossings come from
:func:`engine.study.critical_runs`.

Entity paths of a sweep recording: per sweep key ``<bridge>_<vehicle>_<class>`` and factor (the shear
factors next to the supports, ``V0R``, …, after the moment factors), the 2D
curve of the mean over the profiles, mean ± std and the critical speed, and the same on the ``speed``
sequence timeline (0.01 km/h per step); ``/summary`` the markdown table of the critical speeds.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import rerun as rr

from engine.errors import InputError
from engine.scenario import ScenarioRun
from engine.study import SweepResult

from . import blueprints
from .recording import (CURVE_ASPECT, CURVE_COLORS, _nice_scale, _safe, _speed_label, save_run_recording,
                        speed_sequence, write_recording)


def sweep_key(sweep: SweepResult) -> str:
    """Entity path part of a sweep: ``<bridge>_<vehicle>_<class>`` (file-name safe)."""
    return _safe(f"{sweep.bridge.name}_{sweep.vehicle.name}_{sweep.roughness}")


def sweep_keys(sweeps: list[SweepResult]) -> list[str]:
    """Unique :func:`sweep_key` of every sweep (``_2``, ``_3``, … appended to repeats)."""
    keys: list[str] = []
    for s in sweeps:
        key, n = sweep_key(s), 2
        while key in keys:
            key, n = f"{sweep_key(s)}_{n}", n + 1
        keys.append(key)
    return keys


def log_sweep(rec: rr.RecordingStream, sweep: SweepResult, key: str | None = None, color_index: int = 0,
              show_name: bool = False) -> None:
    """Mean ± standard deviation of every factor versus speed, with its critical speed.

    On the ``speed`` sequence timeline (0.01 km/h units): ``/daf/<factor>/<key>/mean``,
    ``…/upper`` (mean + std), ``…/lower`` (mean − std), ``…/critical`` (one marker).
    Static 2D curves (x = speed in km/h, y = factor; the ``/curves/<factor>`` entity carries a
    ``Transform3D`` scale ``(1, -s, 1)`` so the factor is drawn upward, exaggerated ``s`` times):
    ``/curves/<factor>/<key>/mean``, ``…/band`` (two strips: mean + std, mean − std),
    ``…/critical`` (labelled point) and, with ``show_name`` (several sweeps in one view),
    ``…/name`` (the vehicle and class at the curve's end).
    """
    key = key or sweep_key(sweep)
    speeds = np.asarray(sweep.speeds_kmh, dtype=float)
    seq = speed_sequence(speeds)
    color = CURVE_COLORS[color_index % len(CURVE_COLORS)]
    faint = tuple(int(c + (255 - c) * 0.5) for c in color)
    label = f"{sweep.vehicle.name}, class {sweep.roughness}"
    for name in _curve_names(sweep):
        mean, std = sweep.mean(name), sweep.std(name)
        crit = sweep.critical(name)
        base = f"/daf/{name}/{key}"
        index = [rr.TimeColumn("speed", sequence=seq)]
        rec.log(f"{base}/mean", rr.SeriesLines(names=f"{label} mean", colors=color, widths=2.0), static=True)
        rec.log(f"{base}/upper", rr.SeriesLines(names=f"{label} mean + std", colors=faint, widths=1.0), static=True)
        rec.log(f"{base}/lower", rr.SeriesLines(names=f"{label} mean − std", colors=faint, widths=1.0), static=True)
        rec.send_columns(f"{base}/mean", indexes=index, columns=rr.Scalars.columns(scalars=mean))
        rec.send_columns(f"{base}/upper", indexes=index, columns=rr.Scalars.columns(scalars=mean + std))
        rec.send_columns(f"{base}/lower", indexes=index, columns=rr.Scalars.columns(scalars=mean - std))
        rec.log(f"{base}/critical", rr.SeriesPoints(names=f"{label} critical {_speed_label(crit.speed_kmh)} km/h",
                                                    markers="diamond", marker_sizes=8.0, colors=color), static=True)
        rec.send_columns(f"{base}/critical", indexes=[rr.TimeColumn("speed", sequence=seq[crit.index:crit.index + 1])],
                         columns=rr.Scalars.columns(scalars=[crit.mean]))
        curves = f"/curves/{name}/{key}"
        rec.log(f"{curves}/mean", rr.LineStrips2D([np.column_stack([speeds, mean])], colors=color,
                                                  radii=rr.components.Radius.ui_points(2.0)), static=True)
        rec.log(f"{curves}/band", rr.LineStrips2D([np.column_stack([speeds, mean + std]),
                                                   np.column_stack([speeds, mean - std])], colors=faint,
                                                  radii=rr.components.Radius.ui_points(1.0)), static=True)
        rec.log(f"{curves}/critical", rr.Points2D(
            [[crit.speed_kmh, crit.mean]], colors=color, radii=rr.components.Radius.ui_points(5.0),
            labels=[f"{name} {crit.mean:.3f} ± {crit.std:.3f} at {_speed_label(crit.speed_kmh)} km/h"],
            show_labels=True), static=True)
        if not show_name:
            continue
        rec.log(f"{curves}/name", rr.Points2D([[speeds[-1], mean[-1]]], colors=color, radii=rr.components.Radius.ui_points(1.0),
                                              labels=[label], show_labels=True), static=True)


def curve_axes(name: str, sweeps: list[SweepResult]) -> tuple[float, float, float, float, float]:
    """``(v0, v1, y0, y1, scale)`` of the 2D curve view of factor ``name``: speed range (km/h),
    factor range (rounded to 0.05, covering mean ± std) and the vertical exaggeration."""
    sweeps = [s for s in sweeps if name in _curve_names(s)]
    speeds = np.concatenate([np.asarray(s.speeds_kmh, dtype=float) for s in sweeps])
    lows = np.concatenate([s.mean(name) - s.std(name) for s in sweeps])
    highs = np.concatenate([s.mean(name) + s.std(name) for s in sweeps])
    v0, v1 = float(speeds.min()), float(speeds.max())
    if v1 - v0 < 1e-9:
        v0, v1 = v0 - 1.0, v1 + 1.0
    y0, y1 = math.floor(float(lows.min()) * 20) / 20, math.ceil(float(highs.max()) * 20) / 20
    if y1 - y0 < 0.05:
        y0, y1 = y0 - 0.05, y1 + 0.05
    return v0, v1, y0, y1, _nice_scale(CURVE_ASPECT * (v1 - v0) / (y1 - y0))


def _log_curve_axes(rec: rr.RecordingStream, name: str, sweeps: list[SweepResult]) -> None:
    """Scale transform, grid lines and tick labels of the 2D curve view of factor ``name``."""
    v0, v1, y0, y1, y_scale = curve_axes(name, sweeps)
    rec.log(f"/curves/{name}", rr.Transform3D(scale=[1.0, -y_scale, 1.0]), static=True)
    y_step = 0.05 if y1 - y0 <= 0.3 else (0.1 if y1 - y0 <= 0.6 else 0.25)
    levels = np.round(np.arange(math.ceil(y0 / y_step - 1e-9) * y_step, y1 + 1e-9, y_step), 4)
    step = 20.0 if v1 - v0 > 100 else (10.0 if v1 - v0 > 30 else (5.0 if v1 - v0 > 10 else 1.0))
    ticks = np.arange(math.ceil(v0 / step) * step, v1 + 1e-9, step)
    thin = rr.components.Radius.ui_points(0.5)
    rec.log(f"/curves/{name}/grid", rr.LineStrips2D(
        [[[v0, y], [v1, y]] for y in levels] + [[[v, y0], [v, y1]] for v in ticks], colors=(225, 225, 225),
        radii=thin), static=True)
    rec.log(f"/curves/{name}/ticks", rr.Points2D(
        [[v0 - 0.04 * (v1 - v0), y] for y in levels] + [[v, y0 - 0.06 * (y1 - y0)] for v in ticks],
        radii=thin, colors=(150, 150, 150),
        labels=[f"{y:.2f}" for y in levels] + [f"{v:g}" for v in ticks], show_labels=True), static=True)


def sweep_summary_markdown(sweeps: list[SweepResult], keys: list[str]) -> str:
    """Markdown table of every sweep's critical speeds (per factor)."""
    lines = ["# Amplification factors versus speed", ""]
    for s, key in zip(sweeps, keys):
        lines += [f"## {s.vehicle.name} on {s.bridge.name}, ISO 8608 class {s.roughness}",
                  "",
                  f"{len(s.speeds_kmh)} speeds from {_speed_label(float(np.min(s.speeds_kmh)))} to "
                  f"{_speed_label(float(np.max(s.speeds_kmh)))} km/h, {s.n_profiles} profile(s) of seed {s.seed}, "
                  f"standard deviation with ddof 1 (entity key `{key}`).",
                  "",
                  "| factor | critical speed (km/h) | mean | std | worst profile |",
                  "|---|---|---|---|---|"]
        for name in _curve_names(s):
            c = s.critical(name)
            lines.append(f"| {name} | {_speed_label(c.speed_kmh)} | {c.mean:.4f} | {c.std:.4f} | {c.worst_profile} |")
        lines.append("")
    lines.append("2D curves: x = speed (km/h), the factor upward (vertically exaggerated); mean (thick), "
                 "mean ± std (thin), critical speed (labelled point). The `speed` timeline counts 0.01 km/h.")
    return "\n".join(lines)


def log_sweeps(rec: rr.RecordingStream, sweeps: list[SweepResult]) -> list[str]:
    """Log several sweeps (e.g. the vehicles and classes of a study) side by side; returns their keys."""
    keys = sweep_keys(sweeps)
    for i, (s, key) in enumerate(zip(sweeps, keys)):
        log_sweep(rec, s, key, color_index=i, show_name=len(sweeps) > 1)
    for name in _factor_union(sweeps):
        _log_curve_axes(rec, name, [s for s in sweeps if name in _curve_names(s)])
    rec.log("/summary", rr.TextDocument(sweep_summary_markdown(sweeps, keys), media_type=rr.MediaType.MARKDOWN),
            static=True)
    return keys


def _curve_names(sweep: SweepResult) -> list[str]:
    """The factors drawn versus speed: the moment factors, then the shear factors next to the supports."""
    return [*sweep.factor_names, *sweep.shear_names]


def _factor_union(sweeps: list[SweepResult]) -> list[str]:
    names: list[str] = []
    for s in sweeps:
        names += [n for n in _curve_names(s) if n not in names]
    return names


def save_sweep_recording(sweeps: SweepResult | Iterable[SweepResult], path) -> Path:
    """Save one sweep or several (e.g. the vehicles and classes of a study) as a rerun recording.

    Parameters
    ----------
    sweeps : SweepResult or iterable of SweepResult
        Each is logged by :func:`log_sweep` under its own key (:func:`sweep_keys`).
    path : str or Path
        Destination ``.rrd``; its folder must exist. Written atomically (temporary file, rename).

    Returns
    -------
    Path
        ``path``. Factors are dimensionless, speeds km/h (the ``speed`` timeline counts
        0.01 km/h); the default blueprint (:func:`explorer.blueprints.sweep_blueprint`) shows
        the 2D curves and the speed-timeline plots of every factor and the critical speeds.

    Raises
    ------
    InputError
        Bad path or no sweep given.
    """
    items = [sweeps] if isinstance(sweeps, SweepResult) else list(sweeps)
    if not items:
        raise InputError("sweep: nothing to record")
    names = _factor_union(items)
    bounds = {}
    for n in names:
        v0, v1, y0, y1, scale = curve_axes(n, items)
        pad_v, pad_y = 0.08 * (v1 - v0), 0.15 * (y1 - y0) * scale
        bounds[n] = ((v0 - pad_v, v1 + pad_v), (-y1 * scale - pad_y, -y0 * scale + pad_y))
    seq = np.concatenate([speed_sequence(s.speeds_kmh) for s in items])
    pad = max(1, int(0.03 * (seq.max() - seq.min())))
    speed_range = (int(seq.min()) - pad, int(seq.max()) + pad)
    return write_recording(path, blueprints.sweep_blueprint(names, bounds, speed_range),
                           lambda rec: log_sweeps(rec, items),
                           "amplification factors versus speed")


def critical_recording_name(sweep: SweepResult, factor: str, speed_kmh: float) -> str:
    """File name ``<bridge>_<vehicle>_<class>_<factor>_<speed>kmh.rrd``, e.g. ``continuous-2x15_5-axle_B_HDAF_97.2kmh.rrd``."""
    return f"{sweep_key(sweep)}_{_safe(factor)}_{_speed_label(speed_kmh)}kmh.rrd"


def record_critical(sweep: SweepResult, runs: dict[str, ScenarioRun], directory) -> list[Path]:
    """For every factor, save the recording of its worst crossing at its critical speed.

    The critical speed of a factor is the speed of its largest mean over the profiles, the
    worst profile the one with the largest value there (:meth:`engine.study.SweepResult.critical`);
    the crossings themselves come from :func:`engine.study.critical_runs` (this module only
    logs). Each is saved by :func:`save_run_recording`.

    Parameters
    ----------
    sweep : SweepResult
    runs : factor name → its critical crossing with histories (:func:`engine.study.critical_runs`).
    directory : str or Path
        Existing folder for the files, named by :func:`critical_recording_name`
        (``<bridge>_<vehicle>_<class>_<factor>_<speed>kmh.rrd``, speed in km/h).

    Returns
    -------
    list of Path
        One path per factor, in ``sweep.factor_names`` order.

    Raises
    ------
    InputError
        ``directory`` does not exist.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise InputError(f"record-critical: folder {str(directory)!r} does not exist")
    paths = []
    for name in sweep.factor_names:
        crit = sweep.critical(name)
        note = (f"profile {crit.worst_profile} of seed {sweep.seed}: the largest {name} at its critical speed "
                f"(sweep mean {crit.mean:.4f} ± {crit.std:.4f} over {sweep.n_profiles} profiles)")
        path = directory / critical_recording_name(sweep, name, crit.speed_kmh)
        paths.append(save_run_recording(runs[name], path, 0, note))
    return paths
