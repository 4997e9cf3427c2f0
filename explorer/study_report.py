"""Views of sweeps and studies: JSON-ready dicts, readable text, CSV tables and the Markdown report.

Units: speeds km/h, x in m from the bridge's left end, factors dimensionless; standard
deviations are sample standard deviations over the profiles (n − 1). Every file is written
to a temporary name and renamed when complete.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from engine.codes import CODES, CSA_S6, allowance_table, code_allowances
from engine.reuse import shared_model
from engine.study import LOCATION_KEYS, STD_DDOF, SweepResult
from engine.study_spec import StudyResult
from engine.files import atomic_write

LOCATION_LABELS = {"max_sagging_x": "max_total_sagging_x_m", "max_hogging_x": "max_total_hogging_x_m"}


def _floats(values) -> list[float]:
    return [float(v) for v in values]


def sweep_dict(result: SweepResult) -> dict:
    """The JSON object of ``vbi sweep --json`` (without ``elapsed_s``, which the caller adds)."""
    return {
        "scenario": {
            "bridge": result.bridge.name, "vehicle": result.vehicle.name, "roughness": result.roughness,
            "seed": result.seed, "n_profiles": result.n_profiles, "approach_m": result.approach,
            "dt_s": result.dt, "integrator": result.integrator,
            "theta": result.theta if result.integrator == "wilson" else None,
            "modes": result.modes, "contact": result.contact,
        },
        "speeds_kmh": _floats(result.speeds_kmh),
        "factors": {name: {"mean": _floats(result.mean(name)), "std": _floats(result.std(name))}
                    for name in result.factor_names},
        "critical": {name: {"speed_kmh": c.speed_kmh, "mean": c.mean, "std": c.std}
                     for name in result.factor_names for c in [result.critical(name)]},
        "locations": {LOCATION_LABELS[key]: {"mean": _floats(result.mean(key)), "std": _floats(result.std(key))}
                      for key in LOCATION_KEYS},
        "shear": {name: {"mean": _floats(result.mean(name)), "std": _floats(result.std(name))}
                  for name in result.shear_names},
        "shear_critical": {name: {"speed_kmh": c.speed_kmh, "mean": c.mean, "std": c.std}
                           for name in result.shear_names for c in [result.critical(name)]},
        "n_simulations": result.n_simulations,
    }


def sweep_text(result: SweepResult, elapsed_s: float) -> str:
    """Readable table: per speed the mean and std of every factor and the mean x of the maxima."""
    names = result.factor_names
    lines = [
        f"{result.vehicle.name} on {result.bridge.name}, road class {result.roughness}, seed {result.seed}: "
        f"{len(result.speeds_kmh)} speed(s) x {result.n_profiles} profile(s) = {result.n_simulations} crossings",
        f"  approach {result.approach:g} m, dt {result.dt:g} s ({result.integrator}), modes {result.modes}, "
        f"{result.contact} tyres; "
        f"mean and std (n-1) over the profiles",
        "",
        "  speed  " + "".join(f"{n:>16}" for n in names) + "   x max sag  x max hog",
        "  km/h   " + "".join(f"{'mean    std':>16}" for _ in names) + "    mean [m]   mean [m]",
    ]
    means = {n: result.mean(n) for n in names}
    stds = {n: result.std(n) for n in names}
    sag, hog = result.mean("max_sagging_x"), result.mean("max_hogging_x")
    for i, v in enumerate(result.speeds_kmh):
        cells = "".join(f"{means[n][i]:>9.4f}{stds[n][i]:>7.4f}" for n in names)
        lines.append(f"  {v:6.2f} {cells}   {sag[i]:9.2f}  {hog[i]:9.2f}")
    lines += ["", "  critical speeds (highest mean over the speeds):"]
    for n in names:
        c = result.critical(n)
        lines.append(f"    {n:<7} {c.mean:.4f} (std {c.std:.4f}) at {c.speed_kmh:g} km/h")
    if result.shear_names:
        lines.append("  shear next to the supports (largest |V| / largest static |V|), critical speeds:")
        for n in result.shear_names:
            c = result.critical(n)
            lines.append(f"    {n:<7} {c.mean:.4f} (std {c.std:.4f}) at {c.speed_kmh:g} km/h")
    lines.append(f"  elapsed {elapsed_s:.2f} s")
    return "\n".join(lines)


def _csv_text(header: list[str], rows) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([repr(float(x)) if isinstance(x, float) or hasattr(x, "dtype") else x for x in row])
    return buffer.getvalue()


def write_text(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8) atomically."""
    return atomic_write(path, lambda handle: handle.write(text), binary=False)


def sweep_tables(result: SweepResult) -> dict[str, str]:
    """CSV texts of one sweep: ``sweep.csv`` (per speed), ``critical.csv``, ``profiles.csv`` (per crossing)."""
    names = [*result.factor_names, *result.shear_names]
    quantities = [*names, *LOCATION_KEYS]
    labels = [LOCATION_LABELS.get(q, q) for q in quantities]
    stats = {q: (result.mean(q), result.std(q)) for q in quantities}
    per_speed = _csv_text(["speed_kmh"] + [f"{label}_{s}" for label in labels for s in ("mean", "std")],
                          ([v] + [stats[q][k][i] for q in quantities for k in (0, 1)]
                           for i, v in enumerate(result.speeds_kmh)))
    critical = _csv_text(["factor", "speed_kmh", "mean", "std", "worst_profile"],
                         ([n, c.speed_kmh, c.mean, c.std, c.worst_profile]
                          for n in names for c in [result.critical(n)]))
    arrays = [result.array(n) for n in names] + [result.max_sagging_x, result.max_hogging_x]
    profiles = _csv_text(["speed_kmh", "profile", *labels],
                         ([v, k] + [a[i, k] for a in arrays]
                          for i, v in enumerate(result.speeds_kmh) for k in range(result.n_profiles)))
    return {"sweep.csv": per_speed, "critical.csv": critical, "profiles.csv": profiles}


# ---------------------------------------------------------------------------
# studies
# ---------------------------------------------------------------------------
STATISTICS = {"highest_mean": "highest mean", "highest_mean_plus_2std": "mean + 2σ", "highest_p95": "95th percentile"}
PERCENTILE = 95.0


def factor_statistics(result: SweepResult, name: str) -> dict[str, float]:
    """The highest over the speeds of three statistics over the profiles of factor ``name``
    (dimensionless): ``highest_mean`` (the mean), ``highest_mean_plus_2std`` (mean + 2 × the sample
    standard deviation, n − 1; 0 for one profile) and ``highest_p95`` (the 95th percentile, numpy's
    default linear interpolation between the ordered profiles), each at its own speed."""
    mean, std = result.mean(name), result.std(name)
    p95 = np.percentile(result.values[name], PERCENTILE, axis=1)
    return {"highest_mean": float(mean.max()), "highest_mean_plus_2std": float((mean + 2.0 * std).max()),
            "highest_p95": float(p95.max())}


def allowance_comparison(result: SweepResult) -> dict:
    """One sweep's factors beside the design-code allowances (docs/model.md §5.1): ``allowances``
    (code → factor name → 1 + allowance, :func:`engine.codes.allowance_table`) and ``statistics``
    (factor name → :func:`factor_statistics`)."""
    model = shared_model(result.bridge)
    return {"bridge": result.bridge.name, "vehicle": result.vehicle.name, "roughness": result.roughness,
            "allowances": allowance_table(model, result.vehicle),
            "statistics": {name: factor_statistics(result, name) for name in result.factor_names}}


def study_dict(study: StudyResult) -> dict:
    """The JSON of a study: its settings, per (bridge, vehicle, class) the :func:`sweep_dict` and the
    :func:`allowance_comparison`."""
    spec = study.spec
    return {
        "study": {
            "name": spec.name, "bridges": [b.name for b in spec.bridges], "vehicles": [v.name for v in spec.vehicles],
            "classes": list(spec.classes), "speeds_kmh": list(spec.speeds_kmh), "n_profiles": spec.n_profiles,
            "seed": spec.seed, "approach_m": spec.approach, "dt_s": spec.dt, "integrator": spec.integrator,
            "theta": spec.theta if spec.integrator == "wilson" else None, "modes": spec.modes,
            "contact": spec.contact, "std_ddof": STD_DDOF,
        },
        "sweeps": [sweep_dict(result) for result in study.sweeps.values()],
        "code_allowances": [allowance_comparison(result) for result in study.sweeps.values()],
        "n_simulations": study.n_simulations,
        "elapsed_s": study.elapsed_s,
    }


def study_tables(study: StudyResult) -> dict[str, str]:
    """CSV texts: ``factors.csv`` (mean, std per speed), ``locations.csv``, ``critical.csv``."""
    factors, locations, critical = [], [], []
    for (b, v, c), r in study.sweeps.items():
        for name in [*r.factor_names, *r.shear_names]:
            mean, std = r.mean(name), r.std(name)
            factors += [[b, v, c, s, name, mean[i], std[i]] for i, s in enumerate(r.speeds_kmh)]
            k = r.critical(name)
            critical.append([b, v, c, name, k.speed_kmh, k.mean, k.std, k.worst_profile])
        sag_m, sag_s, hog_m, hog_s = (r.mean("max_sagging_x"), r.std("max_sagging_x"),
                                      r.mean("max_hogging_x"), r.std("max_hogging_x"))
        locations += [[b, v, c, s, sag_m[i], sag_s[i], hog_m[i], hog_s[i]] for i, s in enumerate(r.speeds_kmh)]
    key = ["bridge", "vehicle", "roughness"]
    return {
        "factors.csv": _csv_text(key + ["speed_kmh", "factor", "mean", "std"], factors),
        "locations.csv": _csv_text(key + ["speed_kmh", "max_total_sagging_x_mean_m", "max_total_sagging_x_std_m",
                                          "max_total_hogging_x_mean_m", "max_total_hogging_x_std_m"], locations),
        "critical.csv": _csv_text(key + ["factor", "speed_kmh", "mean", "std", "worst_profile"], critical),
    }


def _table_groups(study: StudyResult) -> list[tuple[str, str, list[str]]]:
    """(bridge name, title, factor names) of every report table, in the paper's order."""
    groups = []
    for bridge in study.spec.bridges:
        names = next(r.factor_names for (b, _, _), r in study.sweeps.items() if b == bridge.name)
        if len(bridge.spans) == 1:
            groups.append((bridge.name, f"Simply supported beam `{bridge.name}`", names))
        else:
            sagging = [n for n in names if "SDAF" in n]
            hogging = [n for n in names if "HDAF" in n]
            title = f"Continuous beam `{bridge.name}`"
            groups.append((bridge.name, f"{title}: sagging (mid-spans)", sagging))
            groups.append((bridge.name, f"{title}: hogging (internal supports)", hogging))
    return groups


def critical_table(study: StudyResult, bridge: str, names: list[str]) -> list[str]:
    """Markdown rows: per vehicle and factor, the highest mean, its std and the critical speed per class."""
    classes = study.spec.classes
    header = "| vehicle | factor | " + " | ".join(
        f"class {c}: highest mean | std | critical speed [km/h]" for c in classes) + " |"
    lines = [header, "|---|---|" + "---:|---:|---:|" * len(classes)]
    for vehicle in study.spec.vehicles:
        for name in names:
            cells = []
            for c in classes:
                k = study.sweeps[(bridge, vehicle.name, c)].critical(name)
                cells.append(f"{k.mean:.4f} | {k.std:.4f} | {k.speed_kmh:.2f}")
            lines.append(f"| {vehicle.name} | {name} | " + " | ".join(cells) + " |")
    return lines


def allowance_table_rows(study: StudyResult, bridge: str) -> list[str]:
    """Markdown: per vehicle, class and factor of ``bridge`` the :func:`factor_statistics` beside every
    code's allowance for the matching effect and the codes whose allowance is below the 95th
    percentile; then the bases of the allowances (loaded lengths, axles, frequencies) and EN 1991-2."""
    header = ("| vehicle | class | factor | " + " | ".join(STATISTICS.values()) + " | "
              + " | ".join(CODES) + " | allowances below the 95th percentile |")
    lines = [header, "|---|---|---|" + "---:|" * (len(STATISTICS) + len(CODES)) + "---|"]
    bases: dict[str, dict[str, None]] = {}
    for (b, v, c), result in study.sweeps.items():
        if b != bridge:
            continue
        comparison = allowance_comparison(result)
        for a in code_allowances(shared_model(result.bridge), result.vehicle):
            label = f"{v}: " if a.code == CSA_S6 else "" if a.factor is None or a.effect == "every effect" \
                else f"{a.effect}: "
            bases.setdefault(f"{a.code} ({a.clause})", {})[label + a.basis] = None
        for name, stats in comparison["statistics"].items():
            allowances = {code: comparison["allowances"][code][name] for code in CODES}
            below = [code for code, x in allowances.items() if x < stats["highest_p95"]]
            lines.append(f"| {v} | {c} | {name} | " + " | ".join(f"{stats[k]:.4f}" for k in STATISTICS) + " | "
                         + " | ".join(f"{x:.4f}" for x in allowances.values()) + f" | {', '.join(below) or 'none'} |")
    lines += ["", "Bases of the allowances:", ""]
    lines += [f"* {code}: {'; '.join(texts)}" for code, texts in bases.items()]
    return lines


def location_table(study: StudyResult) -> list[str]:
    """Markdown rows: range over the speeds of the mean x of the maximum total sagging and hogging moment."""
    lines = ["| bridge | vehicle | class | mean x of max sagging [m] (min – max over speeds) "
             "| mean x of max hogging [m] (min – max over speeds) |", "|---|---|---|---:|---:|"]
    for (b, v, c), r in study.sweeps.items():
        sag, hog = r.mean("max_sagging_x"), r.mean("max_hogging_x")
        hogging = f"{hog.min():.2f} – {hog.max():.2f}" if len(r.bridge.spans) > 1 else "— (simply supported)"
        lines.append(f"| {b} | {v} | {c} | {sag.min():.2f} – {sag.max():.2f} | {hogging} |")
    return lines


def study_markdown(study: StudyResult, figures: list[str] | None, figures_note: str = "",
                   machine: str = "") -> str:
    """The Markdown report of a study (``figures``: relative PNG paths, or ``None`` if not drawn)."""
    spec = study.spec
    speeds = spec.speeds_kmh
    scheme = f"Wilson-θ (θ = {spec.theta!r})" if spec.integrator == "wilson" else "Newmark average acceleration"
    lines = [
        f"# VBI study `{spec.name}`",
        "",
        f"{len(spec.bridges)} bridge(s) × {len(spec.vehicles)} vehicle(s) × {len(spec.classes)} road class(es) × "
        f"{len(speeds)} speed(s) ({speeds[0]:g}–{speeds[-1]:g} km/h) × {spec.n_profiles} profile(s) = "
        f"**{study.n_simulations:,} coupled simulations**, computed in {study.elapsed_s:.1f} s"
        + (f" ({study.n_loaded_units} work units taken from the resume store)" if study.n_loaded_units else "")
        + (f" on {machine}" if machine else "") + ".",
        "",
        f"Settings: ISO 8608 profiles of seed {spec.seed} (profile k depends only on the seed and k; the same "
        f"profiles at every speed), {spec.approach:g} m approach, Δt = {spec.dt:g} s, {scheme}. Factors as in "
        "docs/model.md §5; mean and sample standard deviation (n − 1) over the profiles. The *critical speed* of a "
        "factor is the speed of its highest mean; the std is the one at that speed.",
    ]
    for bridge, title, names in _table_groups(study):
        lines += ["", f"## {title}", "", *critical_table(study, bridge, names)]
    for bridge in study.spec.bridges:
        names = next(r.shear_names for (b, _, _), r in study.sweeps.items() if b == bridge.name)
        lines += ["", f"## Shear next to the supports: `{bridge.name}`", "",
                  "The shear amplification factor at the node one element right (R) or left (L) of support j "
                  "(V0R: next to the left end): the largest total |V| over the crossing / the largest static |V| "
                  "there (docs/model.md §5).", "", *critical_table(study, bridge.name, names)]
    for bridge in study.spec.bridges:
        lines += ["", f"## Design-code allowances: `{bridge.name}`", "",
                  "Per vehicle, class and factor, the highest over the speeds of the mean, of the mean + 2σ and of "
                  "the 95th percentile over the profiles, beside each code's allowance as 1 + allowance for the "
                  "matching effect (sagging factors: positive moment; hogging factors: negative moment; "
                  "docs/model.md §5.1).", "", *allowance_table_rows(study, bridge.name)]
    lines += ["", "## Location of the maximum total moment", "",
              "x from the bridge's left end; per speed the mean over the profiles.", "", *location_table(study)]
    lines += ["", "## Figures", ""]
    if figures is None:
        lines.append(figures_note)
    else:
        lines += [f"![{Path(f).stem}]({f})" for f in figures]
    lines += ["", "## Files", "",
              "* `factors.csv` — bridge, vehicle, class, speed, factor, mean, std (every speed; the shear "
              "factors as V0R, V1L, …)",
              "* `locations.csv` — mean and std of the x of the maximum total sagging and hogging moment per speed",
              "* `critical.csv` — critical speed, highest mean, its std and the worst profile per factor",
              "* `study.json` — the settings, every per-speed result and the design-code allowances beside "
              "the statistics of their factors (`code_allowances`)",
              "* `units/` — the resume store: one `.npz` per work unit with every profile's values "
              "(`vbi study ... --resume` reuses it)", ""]
    return "\n".join(lines)


def write_study(study: StudyResult, out: Path, figures: list[str] | None, figures_note: str = "",
                machine: str = "") -> list[Path]:
    """Write report.md, study.json and the CSV tables to ``out`` (atomically); returns the paths."""
    out.mkdir(parents=True, exist_ok=True)
    written = [write_text(out / name, text) for name, text in study_tables(study).items()]
    written.append(write_text(out / "study.json", json.dumps(study_dict(study), indent=1) + "\n"))
    written.append(write_text(out / "report.md", study_markdown(study, figures, figures_note, machine)))
    return written


def study_text(study: StudyResult) -> str:
    """Short terminal summary: the critical speed of every factor per (bridge, vehicle, class)."""
    lines = [f"study {study.spec.name}: {study.n_simulations:,} simulations in {study.elapsed_s:.1f} s"]
    for (b, v, c), r in study.sweeps.items():
        crit = "  ".join(f"{n} {k.mean:.3f}@{k.speed_kmh:g}" for n in r.factor_names for k in [r.critical(n)])
        lines.append(f"  {b} / {v} / class {c}: {crit}")
    return "\n".join(lines)
