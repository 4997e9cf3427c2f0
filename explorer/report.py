"""Plain views of engine results for the command line: JSON-ready dicts, readable text, history files.

Units in every dict: m, N, N·m, Hz, s, km/h (named in the keys where not SI).
Moments in ``sections`` are magnitudes (sagging at mid-spans, hogging at supports);
deflections are downward positive.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dataclasses import asdict

from engine.codes import EN_1991_2, EN_1991_2_NOTE, allowance_table, code_allowances
from engine.simulation import lift_off_intervals
from engine.files import atomic_write

N_BRIDGE_FREQUENCIES = 10  # bridge frequencies listed in reports


def _bridge_dict(model) -> dict:
    b = model.bridge
    return {
        "name": b.name, "spans_m": list(b.spans), "element_length_m": b.element_length,
        "n_elements": model.n_nodes - 1, "n_free_dofs": model.n_free,
        "frequencies_hz": [float(f) for f in model.frequencies_hz[:N_BRIDGE_FREQUENCIES]],
        "rayleigh_alpha": float(model.alpha), "rayleigh_beta": float(model.beta),
        "support_stiffness_n_per_m": None if b.support_stiffness is None else list(b.support_stiffness),
        "rotational_stiffness_nm_per_rad": None if b.rotational_stiffness is None else list(b.rotational_stiffness),
        "damage": [{"x_start_m": d.x_start, "x_end_m": d.x_end, "factor": d.factor} for d in b.damage],
    }


def _vehicle_dict(vehicle) -> dict:
    return {
        "name": vehicle.name, "model": vehicle.model, "n_axles": vehicle.n_axles, "n_dof": vehicle.n_dof,
        "axle_offsets_m": [float(x) for x in vehicle.axle_offsets],
        "static_loads_n": [float(p) for p in vehicle.static_loads],
        "frequencies_hz": [float(f) for f in vehicle.frequencies_hz],
    }


def _allowances_dict(model, vehicle) -> dict:
    """``code_allowances`` (code → factor name → 1 + allowance) and ``code_allowance_details`` (one
    :class:`~engine.codes.Allowance` a row: code, clause, effect, factor or None, factors, basis)."""
    details = [asdict(a) | {"factors": list(a.factors)} for a in code_allowances(model, vehicle)]
    return {"code_allowances": allowance_table(model, vehicle), "code_allowance_details": details}


def info_dict(model, vehicle, static) -> dict:
    """Frequencies of bridge and vehicle, the static maximum moment at every reference section and the
    design-code allowances (docs/model.md §5.1)."""
    sections = {}
    for s in model.sections:
        value = static.moment_max[s.node] if s.kind == "sagging" else -static.moment_min[s.node]
        sections[s.name] = {"x": s.x, "kind": s.kind, "static_max_moment": float(value)}
    return {"bridge": _bridge_dict(model), "vehicle": _vehicle_dict(vehicle), "sections": sections,
            **_allowances_dict(model, vehicle)}


def run_dict(run) -> dict:
    """The JSON object of ``vbi run --json`` for profile 0 of a :class:`~engine.scenario.ScenarioRun`."""
    sc, f = run.scenario, run.factors
    data = {
        "scenario": {
            "bridge": sc.bridge.name, "vehicle": sc.vehicle.name, "speed_kmh": sc.speed_kmh,
            "speed_m_s": sc.speed, "road": sc.road.describe(), "approach_m": sc.approach,
            "integrator": sc.integrator, "dt_s": sc.dt, "theta": sc.theta if sc.integrator == "wilson" else None,
            "modes": sc.modes, "contact": sc.contact, "acceleration_m_s2": sc.acceleration,
            "n_steps": run.result.n_steps if run.result is not None else None,
        },
        "factors": {name: float(values[0]) for name, values in f.values.items()},
        **_allowances_dict(run.model, sc.vehicle),
        **_results_dict(run.model, f, run.result, sc.contact),
        "vehicle": _vehicle_dict(sc.vehicle),
        "vehicles": None if run.result is None else [
            _event_vehicle_dict(run.result, sc.vehicle.name, sc.vehicle, "left-to-right", sc.speed_kmh, sc.acceleration,
                                -sc.approach, None, slice(0, sc.vehicle.n_axles))],
        "elapsed_s": run.elapsed_s,
    }
    return data


def _results_dict(model, f, result, contact: str) -> dict:
    """The keys of a run's results (profile 0): ``sections``, ``shear``, ``max_total_sagging``/``hogging``,
    ``contact`` (every axle in order) and ``bridge``."""
    return {
        "sections": {
            name: {"x": s.section.x, "kind": s.section.kind, "static_max_moment": s.static_max_moment,
                   "total_max_moment": float(s.total_max_moment[0]), "max_deflection": float(s.max_deflection[0]),
                   "static_max_shear": s.static_max_shear,
                   "total_max_shear": None if s.total_max_shear is None else float(s.total_max_shear[0])}
            for name, s in f.sections.items()
        },
        "shear": {
            name: {"x": r.x, "static_max_shear": r.static_max_shear, "total_max_shear": float(r.total_max_shear[0]),
                   "factor": float(r.factor[0])}
            for name, r in f.shear.items()
        },
        "max_total_sagging": {"value": float(f.max_total_sagging[0]), "x": float(f.max_total_sagging_x[0])},
        "max_total_hogging": {"value": float(f.max_total_hogging[0]), "x": float(f.max_total_hogging_x[0])},
        "contact": {
            "model": contact,
            "min_total_force": [float(c) for c in f.min_contact_force[0]],
            "loss_of_contact": bool(np.any(f.min_contact_force[0] <= 0.0)),
            "lift_off": lift_off_intervals(result) if result is not None else None,
            "unsettled_steps": int(result.unsettled_steps[0]) if result is not None else None,
        },
        "bridge": _bridge_dict(model) | ({"modes_integrated": result.n_modes} if result is not None else {}),
    }


def _event_vehicle_dict(result, name: str, vehicle, direction: str, speed_kmh: float, acceleration: float,
                        entry_position: float, time_offset: float | None, axles: slice, profile: int = 0) -> dict:
    """One vehicle of a run's ``vehicles`` list: its name and model, direction, speed (km/h), acceleration
    (m/s²), front axle at t = 0 (m) and time offset (s, or None), and per axle its offset (m), static load,
    smallest and largest total contact force (N) and lift-off intervals (the objects of ``contact.lift_off``)."""
    intervals = lift_off_intervals(result, profile)[axles]
    forces = result.contact_forces[profile][:, axles]
    return {
        "name": name, "vehicle": vehicle.name, "direction": direction, "speed_kmh": float(speed_kmh),
        "acceleration_m_s2": float(acceleration), "entry_position_m": float(entry_position),
        "time_offset_s": None if time_offset is None else float(time_offset),
        "axles": [{"axle": i + 1, "offset_m": float(vehicle.axle_offsets[i]),
                   "static_load_n": float(vehicle.static_loads[i]),
                   "min_total_force": float(forces[:, i].min()), "max_total_force": float(forces[:, i].max()),
                   "loss_of_contact": bool(forces[:, i].min() <= 0.0), "lift_off": intervals[i]}
                  for i in range(vehicle.n_axles)],
    }


def event_dict(run) -> dict:
    """The JSON object of ``vbi run --scenario … --json`` for profile 0 of an :class:`~engine.traffic.EventRun`:
    the keys of :func:`run_dict` (``scenario`` describes the event, its ``vehicle``/``speed_kmh``/
    ``acceleration_m_s2`` those of the first vehicle; ``vehicle`` is the first vehicle; ``contact`` lists every
    axle of the event in order) and ``vehicles``, one entry per vehicle."""
    ev, f, r = run.event, run.factors, run.result
    first = ev.vehicles[0]
    data = {
        "scenario": {
            "name": ev.name, "bridge": ev.bridge.name, "vehicle": first.vehicle.name, "speed_kmh": first.speed_kmh,
            "speed_m_s": first.speed, "road": ev.road.describe(), "approach_m": ev.approach,
            "integrator": ev.integrator, "dt_s": ev.dt, "theta": ev.theta if ev.integrator == "wilson" else None,
            "modes": ev.modes, "contact": ev.contact, "acceleration_m_s2": first.acceleration,
            "n_steps": r.n_steps, "n_vehicles": len(ev.vehicles),
            "static_reference": "crawl" if ev.single else "event trajectory",
        },
        "factors": {name: float(values[0]) for name, values in f.values.items()},
        **_allowances_dict(run.model, run.convoy),
    }
    data.update(_results_dict(run.model, f, r, ev.contact))
    data["vehicle"] = _vehicle_dict(first.vehicle)
    data["vehicles"] = [
        _event_vehicle_dict(r, v.name, v.vehicle, v.direction, v.speed_kmh, v.acceleration, m.x0, v.time_offset, axles)
        for v, m, axles in zip(ev.vehicles, ev.motions, run.convoy.axle_ranges)]
    data["elapsed_s"] = run.elapsed_s
    return data


def event_text(data: dict) -> str:
    """Readable text of :func:`event_dict`'s object."""
    sc = data["scenario"]
    lines = [f"{sc['name']}: {sc['n_vehicles']} vehicle(s) on {sc['bridge']}, road: {sc['road']}",
             f"  {sc['n_steps']} steps of {sc['dt_s']:g} s ({sc['integrator']}), approach {sc['approach_m']:g} m, "
             f"{_modes_text(data)}, {sc['contact']} tyres; static reference: {sc['static_reference']}"]
    for k, v in enumerate(data["vehicles"]):
        entry = (f"front axle at x = {v['entry_position_m']:g} m at t = 0" if v["time_offset_s"] is None or
                 v["time_offset_s"] == 0 else f"{v['time_offset_s']:g} s after the start (x = {v['entry_position_m']:g} m at t = 0)")
        accel = f", accelerating at {v['acceleration_m_s2']:g} m/s²" if v["acceleration_m_s2"] > 0 else \
            (f", braking at {-v['acceleration_m_s2']:g} m/s²" if v["acceleration_m_s2"] < 0 else "")
        lines.append(f"  vehicle {k + 1} {v['name']} ({v['vehicle']}): {v['direction']} at {v['speed_kmh']:.1f} km/h"
                     f"{accel}, {entry}")
    lines += [f"  bridge f (Hz): {_hz(data['bridge']['frequencies_hz'][:4])}", "", *_results_lines(data)]
    for k, v in enumerate(data["vehicles"]):
        forces = ", ".join(f"axle {a['axle']} {a['min_total_force'] / 1e3:.1f} kN" for a in v["axles"])
        flag = "  LOSS OF CONTACT" if any(a["loss_of_contact"] for a in v["axles"]) else ""
        lines.append(f"  vehicle {k + 1} min contact force: {forces}{flag}")
        if sc["contact"] == "unilateral":
            lines.append(f"  vehicle {k + 1} " + _lift_off_text([a["lift_off"] for a in v["axles"]]))
    return "\n".join(lines + _files_lines(data))


def _hz(values) -> str:
    return ", ".join(f"{v:.3g}" for v in values) if len(values) else "none (no dynamics)"


def _supports_text(b: dict) -> str:
    """The supports and damage of a bridge dict (:func:`_bridge_dict`) in words."""
    springs, rotational = b["support_stiffness_n_per_m"], b["rotational_stiffness_nm_per_rad"]
    text = "pinned" if springs is None else "vertical springs " + ", ".join(f"{k:.3g}" for k in springs) + " N/m"
    if rotational is not None:
        text += "; rotational springs " + ", ".join(f"{k:.3g}" for k in rotational) + " N·m/rad"
    for d in b["damage"]:
        text += f"; EI × {d['factor']:g} over x = {d['x_start_m']:g}..{d['x_end_m']:g} m"
    return text


def event_info_dict(model, event, static) -> dict:
    """:func:`info_dict` of an event of several vehicles (:class:`~engine.traffic.Event`): ``vehicle`` is its
    first vehicle, ``vehicles`` every vehicle (its ``_vehicle_dict`` with ``name``, ``vehicle``, ``direction``,
    ``speed_kmh``, ``acceleration_m_s2``, ``entry_position_m``) and the static maxima those of the event's
    static reference (docs/model.md §4.4)."""
    data = info_dict(model, event.vehicles[0].vehicle, static) | _allowances_dict(model, event.convoy)
    data["scenario"] = {"name": event.name, "static_reference": "crawl" if event.single else "event trajectory"}
    data["vehicles"] = [_vehicle_dict(v.vehicle) | {"name": v.name, "vehicle": v.vehicle.name, "direction": v.direction,
                                                   "speed_kmh": v.speed_kmh, "acceleration_m_s2": v.acceleration,
                                                   "entry_position_m": m.x0}
                        for v, m in zip(event.vehicles, event.motions)]
    return data


def _vehicle_lines(v: dict, label: str) -> list[str]:
    return [f"{label} ({v['model']}): {v['n_axles']} axle(s), {v['n_dof']} DOF, "
            f"static loads {', '.join(f'{p / 1e3:g}' for p in v['static_loads_n'])} kN",
            f"        natural frequencies (Hz): {_hz(v['frequencies_hz'])}"]


def info_text(data: dict) -> str:
    """Readable text of :func:`info_dict`'s (or :func:`event_info_dict`'s) object."""
    b = data["bridge"]
    lines = [
        f"bridge  {b['name']}: spans {' + '.join(f'{s:g}' for s in b['spans_m'])} m, {b['n_elements']} elements",
        f"        natural frequencies (Hz): {_hz(b['frequencies_hz'][:6])}",
        f"        supports: {_supports_text(b)}",
    ]
    if "vehicles" in data:
        for k, v in enumerate(data["vehicles"]):
            lines += _vehicle_lines(v, f"vehicle {k + 1} {v['name']}: {v['vehicle']}, {v['direction']} at "
                                       f"{v['speed_kmh']:.1f} km/h")
        lines.append(f"static maxima of the {data['scenario']['static_reference']} (docs/model.md §4.4)")
    else:
        lines += _vehicle_lines(data["vehicle"], f"vehicle {data['vehicle']['name']}")
    lines += ["", "section  kind      x [m]   static max moment [kN·m]"]
    for name, s in data["sections"].items():
        lines.append(f"{name:<8} {s['kind']:<8} {s['x']:6.2f}   {s['static_max_moment'] / 1e3:12.1f}")
    lines += ["", "design-code allowances, 1 + allowance (docs/model.md §5.1):",
              f"{'code':<20} {'clause':<14} {'effect':<13} {'factor':>6}   basis"]
    for a in data["code_allowance_details"]:
        factor = "—" if a["factor"] is None else f"{a['factor']:.4f}"
        lines.append(f"{a['code']:<20} {a['clause']:<14} {a['effect']:<13} {factor:>6}   {a['basis']}")
    return "\n".join(lines)


def allowances_text(factors: dict[str, float], table: dict[str, dict[str, float]], indent: str = "  ") -> list[str]:
    """The lines of a table: one column per computed factor (``factors``: name → this run's value,
    the first row), one row per code of ``table`` (code → factor name → 1 + allowance,
    :func:`engine.codes.allowance_table`), and EN 1991-2's note."""
    width = max([6, *map(len, factors), *(len(f"{v:.4f}") for v in factors.values())]) + 2   # columns never touch
    code_width = max(map(len, table)) + 2
    lines = [f"{indent}the factors and the design-code allowances, 1 + allowance (docs/model.md §5.1):",
             f"{indent}  {'':<{code_width}}" + "".join(f"{n:>{width}}" for n in factors),
             f"{indent}  {'this run':<{code_width}}" + "".join(f"{v:>{width}.4f}" for v in factors.values())]
    for code, row in table.items():
        lines.append(f"{indent}  {code:<{code_width}}" + "".join(f"{row[n]:>{width}.4f}" for n in factors))
    lines.append(f"{indent}  {EN_1991_2}: {EN_1991_2_NOTE}")
    return lines


def run_text(data: dict) -> str:
    sc = data["scenario"]
    lines = [
        f"{sc['vehicle']} on {sc['bridge']} at {sc['speed_kmh']:.1f} km/h, road: {sc['road']}",
        f"  {sc['n_steps']} steps of {sc['dt_s']:g} s ({sc['integrator']}), approach {sc['approach_m']:g} m, "
        f"{_modes_text(data)}, {sc['contact']} tyres"
        + (f", accelerating at {sc['acceleration_m_s2']:g} m/s²" if sc.get("acceleration_m_s2") else ""),
        f"  bridge f (Hz): {_hz(data['bridge']['frequencies_hz'][:4])};  vehicle f (Hz): {_hz(data['vehicle']['frequencies_hz'])}",
        "",
        *_results_lines(data),
    ]
    contact = data["contact"]
    forces = ", ".join(f"axle {i + 1} {c / 1e3:.1f} kN" for i, c in enumerate(contact["min_total_force"]))
    flag = "  LOSS OF CONTACT" if contact["loss_of_contact"] else ""
    lines.append(f"  min contact force: {forces}{flag}")
    if contact["model"] == "unilateral":
        lines.append("  " + _lift_off_text(contact["lift_off"]))
    return "\n".join(lines + _files_lines(data))


def _results_lines(data: dict) -> list[str]:
    """The sections, factors beside the codes' allowances, shear and largest moments of a run's dict."""
    lines = ["  section  x [m]   static max [kN·m]   total max [kN·m]   max deflection [mm]"]
    for name, s in data["sections"].items():
        lines.append(f"  {name:<7} {s['x']:6.2f}   {s['static_max_moment'] / 1e3:14.1f}   "
                     f"{s['total_max_moment'] / 1e3:14.1f}   {s['max_deflection'] * 1e3:16.2f}")
    lines += ["", "  factors: " + "  ".join(f"{k} {v:.4f}" for k, v in data["factors"].items())]
    lines += allowances_text(data["factors"], data["code_allowances"])
    if data.get("shear"):
        lines += ["", "  shear next to the supports  x [m]   static max [kN]   total max [kN]   factor"]
        for name, v in data["shear"].items():
            lines.append(f"  {name:<27} {v['x']:6.2f}   {v['static_max_shear'] / 1e3:15.1f}   "
                         f"{v['total_max_shear'] / 1e3:14.1f}   {v['factor']:6.4f}")
    sag, hog = data["max_total_sagging"], data["max_total_hogging"]
    lines.append(f"  max total sagging {sag['value'] / 1e3:.1f} kN·m at x = {sag['x']:.2f} m;"
                 f" max total hogging {hog['value'] / 1e3:.1f} kN·m at x = {hog['x']:.2f} m")
    return lines


def _files_lines(data: dict) -> list[str]:
    """The files written and the time taken."""
    lines = []
    if "out" in data:
        lines.append(f"  time histories written to {data['out']}")
    if "rrd" in data:
        lines.append(f"  rerun recording written to {data['rrd']} (open it with: rerun {data['rrd']})")
    return lines + [f"  elapsed {data['elapsed_s']:.3f} s"]


def _modes_text(data: dict) -> str:
    n, total = data["bridge"].get("modes_integrated"), data["bridge"]["n_free_dofs"]
    if n is None:
        return f"modes {data['scenario']['modes']}"
    return "all bridge modes" if n == total else f"{n} of {total} bridge modes + static correction"


def _lift_off_text(lift_off: list) -> str:
    if not any(lift_off):
        return "lift-off: none"
    parts = []
    for i, intervals in enumerate(lift_off):
        if intervals:
            longest = max(intervals, key=lambda item: item["duration"])
            parts.append(f"axle {i + 1} {len(intervals)}x (longest {longest['duration'] * 1e3:.0f} ms at "
                         f"x = {longest['x_start']:.2f} m, gap {longest['max_gap'] * 1e3:.1f} mm)")
    return "lift-off: " + "; ".join(parts)


def history_columns(run) -> dict[str, np.ndarray]:
    """Named 1-D columns of profile 0's time histories (SI units in the names)."""
    r = run.result
    axles, dofs = _history_names(run)
    columns: dict[str, np.ndarray] = {"time_s": r.time, "front_x_m": r.front_position}
    for i, axle in enumerate(axles):
        columns[f"{axle}_x_m"] = r.axle_positions[:, i]
        columns[f"{axle}_road_m"] = r.road_heights[0, :, i]
        columns[f"{axle}_contact_N"] = r.contact_forces[0, :, i]
        columns[f"{axle}_in_contact"] = r.in_contact[0, :, i].astype(float)
        columns[f"{axle}_compression_m"] = r.compression[0, :, i]
    for d, dof in enumerate(dofs):
        columns[dof] = r.vehicle_displacements[0, :, d]
    for j, x in enumerate(r.x_nodes):
        columns[f"moment_N_m_x{x:g}"] = r.moments[0, :, j]
    for j, x in enumerate(r.x_nodes):
        columns[f"static_moment_N_m_x{x:g}"] = r.static_moments[:, j]
    for j, x in enumerate(r.x_nodes):
        columns[f"deflection_m_x{x:g}"] = r.deflection[0, :, j]
    for j, x in enumerate(r.x_nodes):
        columns[f"shear_N_x{x:g}"] = r.shears[0, :, j]
    for j, x in enumerate(r.x_nodes):
        columns[f"static_shear_N_x{x:g}"] = r.static_shears[:, j]
    return columns


def _history_names(run) -> tuple[list[str], list[str]]:
    """Column stems of every axle and vehicle DOF: ``axle<i>`` and ``vehicle_dof<d>`` for one vehicle,
    ``vehicle<k>_axle<i>`` and ``vehicle<k>_dof<d>`` (numbered within vehicle k) for an event
    (:class:`~engine.traffic.EventRun`)."""
    convoy = getattr(run, "convoy", None)
    if convoy is None:
        r = run.result
        return ([f"axle{i + 1}" for i in range(r.axle_positions.shape[1])],
                [f"vehicle_dof{d + 1}" for d in range(r.vehicle_displacements.shape[2])])
    axles = [f"vehicle{k + 1}_axle{i + 1}" for k, v in enumerate(convoy.members) for i in range(v.n_axles)]
    dofs = [f"vehicle{k + 1}_dof{d + 1}" for k, v in enumerate(convoy.members) for d in range(v.n_dof)]
    return axles, dofs


def write_histories(run, path: Path) -> None:
    """Write profile 0's histories to ``path`` (.csv or .npz), atomically (temporary file + rename)."""
    path = Path(path)

    def write(handle) -> None:
        if path.suffix.lower() == ".npz":
            r = run.result
            np.savez_compressed(
                handle, time=r.time, front_position=r.front_position, axle_positions=r.axle_positions,
                x_nodes=r.x_nodes, moments=r.moments[0], static_moments=r.static_moments, shears=r.shears[0],
                static_shears=r.static_shears,
                deflection=r.deflection[0], contact_forces=r.contact_forces[0],
                static_loads=r.static_loads, vehicle_displacements=r.vehicle_displacements[0],
                road_heights=r.road_heights[0], in_contact=r.in_contact[0], compression=r.compression[0],
                speed=r.speed, dt=r.dt,
            )
        else:
            columns = history_columns(run)
            table = np.column_stack(list(columns.values()))
            np.savetxt(handle, table, delimiter=",", header=",".join(columns), comments="", fmt="%.10g")

    atomic_write(path, write)
