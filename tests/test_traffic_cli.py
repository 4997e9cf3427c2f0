"""``vbi run --scenario``: scenario files of several vehicles, their JSON, histories and recordings, and every
bad field refused in one line (exit 2, nothing written)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from engine.event_file import load_event, scenario_names, scenario_path
from engine.traffic import run_event
from explorer import recording
from explorer.cli import main
from test_recording import Recording

PAIR = '''
name = "pair"
bridge = "simply-supported-15"
approach = 10
[road]
roughness = "A"
seed = 3
[[vehicles]]
preset = "2-axle"
name = "east"
speed_kmh = 70
direction = "left-to-right"
entry_position = -10
[[vehicles]]
preset = "5-axle"
name = "west"
speed_kmh = 60
direction = "right-to-left"
time_offset = 0.5
acceleration = -1.0
'''


def run_cli(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


@pytest.fixture()
def pair_file(tmp_path):
    path = tmp_path / "pair.toml"
    path.write_text(PAIR)
    return path


def test_the_presets_are_shipped_and_load():
    assert {"following-pair", "meeting-pair", "meeting-damaged-braking"} <= set(scenario_names())
    done = load_event("meeting-damaged-braking")        # the case: two 5-axle trucks, one braking
    assert done.bridge.name == "continuous-2x15-damaged" and done.bridge.damage
    assert [v.vehicle.name for v in done.vehicles] == ["5-axle", "5-axle"]
    assert {v.direction for v in done.vehicles} == {"left-to-right", "right-to-left"}
    assert sorted(v.acceleration for v in done.vehicles)[0] < 0
    follow = load_event("following-pair")
    assert [v.direction for v in follow.vehicles] == ["left-to-right"] * 2
    X = follow.positions(np.array([0.0]))
    assert X[0, 0] - X[0, 5] == pytest.approx(80 / 3.6 * 2.0)      # a 2 s headway at 80 km/h


def test_run_scenario_json_keeps_the_keys_and_adds_every_vehicle(capsys, pair_file, tmp_path):
    status, out, err = run_cli(capsys, "run", "--scenario", str(pair_file), "--json", "--out", str(tmp_path / "h.npz"))
    assert status == 0, err
    data = json.loads(out)
    status, single, _ = run_cli(capsys, "run", "--approach", "5", "--speed", "60", "--json")
    assert set(json.loads(single)) <= set(data)                   # the single run's keys stay
    assert len(json.loads(single)["vehicles"]) == 1
    vehicles = data["vehicles"]
    assert [(v["name"], v["vehicle"], v["direction"]) for v in vehicles] == [
        ("east", "2-axle", "left-to-right"), ("west", "5-axle", "right-to-left")]
    assert vehicles[1]["speed_kmh"] == 60 and vehicles[1]["acceleration_m_s2"] == -1.0
    assert [len(v["axles"]) for v in vehicles] == [2, 5]
    # per axle: the histories' extremes, in the event's axle order as contact.min_total_force
    forces = np.load(tmp_path / "h.npz")["contact_forces"]
    axles = [a for v in vehicles for a in v["axles"]]
    assert [a["min_total_force"] for a in axles] == pytest.approx(forces.min(axis=0).tolist())
    assert [a["max_total_force"] for a in axles] == pytest.approx(forces.max(axis=0).tolist())
    assert data["contact"]["min_total_force"] == pytest.approx(forces.min(axis=0).tolist())
    assert all(a["lift_off"] == [] for a in axles)                # bilateral tyres
    # the factors are the engine's
    run = run_event(load_event(pair_file))
    assert data["factors"] == pytest.approx({k: float(v[0]) for k, v in run.factors.values.items()}, rel=1e-12)
    assert data["scenario"]["n_vehicles"] == 2 and data["scenario"]["static_reference"] == "event trajectory"


def test_lift_offs_are_kept_per_vehicle_and_axle(capsys, tmp_path):
    text = PAIR.replace('roughness = "A"\nseed = 3', 'kind = "bump"\nheight = 0.12\nlength = 0.5\nposition = 7.25')
    path = tmp_path / "bump.toml"
    path.write_text(text.replace('approach = 10', 'approach = 10\ncontact = "unilateral"'))
    status, out, err = run_cli(capsys, "run", "--scenario", str(path), "--json")
    assert status == 0, err
    data = json.loads(out)
    per_vehicle = [a["lift_off"] for v in data["vehicles"] for a in v["axles"]]
    assert per_vehicle == data["contact"]["lift_off"]
    assert any(per_vehicle[:2]) and any(per_vehicle[2:])          # both trucks jump off the bump
    for v in data["vehicles"]:
        for a in v["axles"]:
            for interval in a["lift_off"]:
                assert 7.0 <= interval["x_start"] <= 8.5 + (4.5 if v["name"] == "east" else 14.0)
                assert interval["duration"] > 0 and interval["max_gap"] > 0


def test_event_recording_names_the_vehicles(pair_file, tmp_path):
    run = run_event(load_event(pair_file))
    rec = Recording(recording.save_event_recording(run, tmp_path / "pair.rrd"))
    r = run.result
    for part, axles in zip(["1_east", "2_west"], run.convoy.axle_ranges):
        for j, i in enumerate(range(axles.start, axles.stop)):
            _, values = rec.scalars(f"/contact/{part}/axle{j + 1}/total")
            np.testing.assert_array_equal(values, r.contact_forces[0, :, i])
    _, bounce = rec.scalars("/vehicle/displacement/2_west/body2_bounce")       # the trailer of the 5-axle truck
    np.testing.assert_array_equal(bounce, r.vehicle_displacements[0, :, run.convoy.dof_ranges[1].start + 2])
    _, points = rec.column("/world/beam/axles", "Points3D:positions", "step")
    assert np.array(points).shape[1] == 7                                        # every vehicle's axles
    (labels,) = rec.column("/world/beam/axles", "Points3D:labels")
    assert labels == ["1.1", "1.2", "2.1", "2.2", "2.3", "2.4", "2.5"]


BAD = [
    ('direction = "right-to-left"', 'direction = "up"', "vehicle 2: direction: unknown direction 'up'"),
    ("speed_kmh = 60\n", "", "vehicle 2: missing key 'speed_kmh'"),
    ("acceleration = -1.0", "acceleration = -4.0", "vehicle 2: acceleration: at -4 m/s² the vehicle stops"),
    ("time_offset = 0.5", "time_offset = 0.5\nentry_position = 30", "vehicle 2: entry_position: give either"),
    ("entry_position = -10", "entry_position = 3", "vehicle 1: entry_position: the front axle must start off"),
    ("speed_kmh = 70", "speed = 70", "vehicle 1: unknown key 'speed'"),
    ('preset = "2-axle"', 'preset = "2-axle"\nfile = "x.toml"', "vehicle 1: preset: give either preset or file"),
    ('preset = "2-axle"', 'preset = "3-axle"', "vehicle 1: vehicle: unknown preset '3-axle'"),
    ('roughness = "A"', 'roughness = "Q"', "road: "),
    ("time_offset = 0.5", "time_offset = -1", "vehicle 2: time_offset: "),
    ('bridge = "simply-supported-15"', 'bridge = "simply-supported-15"\ndt = 0', "dt: "),
]


@pytest.mark.parametrize("old, new, message", BAD)
def test_bad_scenario_fields_are_one_line_errors_and_nothing_is_written(capsys, tmp_path, old, new, message):
    assert old in PAIR
    path = tmp_path / "bad.toml"
    path.write_text(PAIR.replace(old, new, 1))
    out = tmp_path / "h.csv"
    status, stdout, err = run_cli(capsys, "run", "--scenario", str(path), "--out", str(out), "--rrd",
                                  str(tmp_path / "r.rrd"))
    assert status == 2 and stdout == ""
    assert err.startswith(f"vbi: error: scenario bad.toml: {message}"), err
    assert err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


@pytest.mark.parametrize("argv, message", [
    (["--scenario", "meeting-pairs"], "scenario: unknown preset 'meeting-pairs'"),
    (["--scenario", "meeting-pair", "--speed", "50"], "speed: --speed does not apply with --scenario"),
    (["--scenario", "meeting-pair", "--bridge", "continuous-3x15"], "bridge: --bridge does not apply"),
    (["--scenario", "missing.toml"], "scenario: "),
    (["--scenario", "meeting-pair", "--max-memory", "0.01"], "max-memory: "),
])
def test_bad_scenario_options(capsys, argv, message):
    status, stdout, err = run_cli(capsys, "run", *argv)
    assert status == 2 and stdout == "" and err.startswith(f"vbi: error: {message}"), err
    assert err.count("\n") == 1


def test_a_scenario_file_names_its_vehicle_and_bridge_files_relative_to_itself(capsys, tmp_path):
    folder = tmp_path / "case"
    folder.mkdir()
    for kind, name in (("vehicles", "5-axle"), ("bridges", "continuous-2x15-damaged")):
        source = Path(scenario_path("meeting-pair")).parent.parent / kind / f"{name}.toml"
        (folder / f"my-{name}.toml").write_text(source.read_text())
    text = Path(scenario_path("meeting-damaged-braking")).read_text()
    text = text.replace('bridge = "continuous-2x15-damaged"', 'bridge = "my-continuous-2x15-damaged.toml"')
    text = text.replace('preset = "5-axle"', 'file = "my-5-axle.toml"')
    (folder / "mine.toml").write_text(text)
    status, out, err = run_cli(capsys, "run", "--scenario", str(folder / "mine.toml"), "--json")
    assert status == 0, err
    status, preset, _ = run_cli(capsys, "run", "--scenario", "meeting-damaged-braking", "--json")
    assert json.loads(out)["factors"] == json.loads(preset)["factors"]


def test_info_scenario_lists_every_vehicle_and_the_events_static_maxima(capsys, pair_file):
    status, out, err = run_cli(capsys, "info", "--scenario", str(pair_file), "--json")
    assert status == 0, err
    info = json.loads(out)
    status, out, _ = run_cli(capsys, "run", "--scenario", str(pair_file), "--json")
    run = json.loads(out)
    assert {k: s["static_max_moment"] for k, s in info["sections"].items()} == \
        {k: s["static_max_moment"] for k, s in run["sections"].items()}
    assert [(v["name"], v["n_axles"], v["direction"]) for v in info["vehicles"]] == [
        ("east", 2, "left-to-right"), ("west", 5, "right-to-left")]
    assert info["code_allowances"] == run["code_allowances"]
    assert len(info["vehicles"][1]["frequencies_hz"]) == 9
    status, _, err = run_cli(capsys, "info", "--scenario", str(pair_file), "--bridge", "continuous-3x15")
    assert status == 2 and err.startswith("vbi: error: bridge: --bridge does not apply with --scenario")
