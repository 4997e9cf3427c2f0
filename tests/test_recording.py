"""Rerun recordings: read every kind back and compare with the engine's arrays."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from engine.errors import InputError
from engine.presets import load_bridge, load_vehicle
from engine.scenario import KMH, RoadSpec, Scenario, run_scenario
from engine.study import critical_runs, sweep
from explorer import recording, sweep_recording
from explorer.cli import main
from rerun_tool import RERUN, rerun_cli



# ---------------------------------------------------------------------------
# reading recordings back
# ---------------------------------------------------------------------------
class Recording:
    """Every chunk of the first recording store of an .rrd, by entity path."""

    def __init__(self, path: Path):
        self.reader = RrdReader(path)
        self.chunks = defaultdict(list)
        for chunk in self.reader.stream():
            self.chunks[chunk.entity_path].append(chunk)

    @property
    def entities(self) -> set[str]:
        return set(self.chunks)

    def timelines(self, entity: str) -> set[str]:
        return {t for c in self.chunks[entity] if not c.is_static for t in c.timeline_names}

    def column(self, entity: str, component: str, timeline: str | None = None):
        """Rows of ``component`` (temporal unless ``timeline`` is None → static), sorted by ``timeline``."""
        index, values = [], []
        for c in self.chunks[entity]:
            batch = c.to_record_batch()
            if component not in batch.schema.names:
                continue
            if timeline is None:
                if c.is_static:
                    values += batch.column(component).to_pylist()
                continue
            if c.is_static or timeline not in batch.schema.names:
                continue
            times = batch.column(timeline)
            if pa.types.is_duration(times.type):
                times = times.cast(pa.int64())
            index += times.to_pylist()
            values += batch.column(component).to_pylist()
        if timeline is None:
            return values
        order = np.argsort(index, kind="stable")
        return np.asarray(index)[order], [values[i] for i in order]

    def scalars(self, entity: str, timeline: str = "step") -> tuple[np.ndarray, np.ndarray]:
        index, values = self.column(entity, "Scalars:scalars", timeline)
        return index, np.array([v[0] for v in values])

    def blueprint_views(self) -> list[tuple[str, str]]:
        """(class identifier, space origin) of every view in the stored default blueprint."""
        (entry,) = self.reader.blueprints()
        views = []
        for chunk in self.reader.stream(store=entry):
            batch = chunk.to_record_batch()
            if "ViewBlueprint:space_origin" in batch.schema.names:
                views.append((batch.column("ViewBlueprint:class_identifier").to_pylist()[0][0],
                              batch.column("ViewBlueprint:space_origin").to_pylist()[0][0]))
        return views


def ns(seconds) -> np.ndarray:
    return np.round(np.asarray(seconds) * 1e9).astype(np.int64)


# ---------------------------------------------------------------------------
# fixtures: tiny cases
# ---------------------------------------------------------------------------
BRIDGE, VEHICLE = "continuous-2x15", "2-axle"


@pytest.fixture(scope="module")
def bump_run():
    """A 12 cm bump on a 5 m approach: both axles lose contact for a few steps."""
    scenario = Scenario(load_bridge(BRIDGE), load_vehicle(VEHICLE), 60 * KMH,
                        road=RoadSpec(kind="bump", height=0.12, length=0.5, position=5.0), approach=5.0)
    return run_scenario(scenario)


@pytest.fixture(scope="module")
def run_file(bump_run, tmp_path_factory):
    return recording.save_run_recording(bump_run, tmp_path_factory.mktemp("run") / "bump.rrd")


@pytest.fixture(scope="module")
def tiny_sweep():
    return sweep(load_bridge(BRIDGE), load_vehicle(VEHICLE), "C", [55.0, 70.0, 85.5], n_profiles=3, approach=5.0)


@pytest.fixture(scope="module")
def sweep_file(tiny_sweep, tmp_path_factory):
    return sweep_recording.save_sweep_recording(tiny_sweep, tmp_path_factory.mktemp("sweep") / "sweep.rrd")


# ---------------------------------------------------------------------------
# single runs
# ---------------------------------------------------------------------------
def test_run_recording_moments_equal_the_engine(bump_run, run_file):
    rec, r = Recording(run_file), bump_run.result
    steps = np.arange(len(r.time))
    names = [s.name for s in bump_run.model.sections]
    assert names == ["C1", "C2", "B1"]
    for s in bump_run.model.sections:
        for kind, expected in (("total", r.moments[0, :, s.node]), ("static", r.static_moments[:, s.node])):
            entity = f"/moment/{s.name}/{kind}"
            assert rec.timelines(entity) == {"time", "step"}
            index, values = rec.scalars(entity)
            np.testing.assert_array_equal(index, steps)
            np.testing.assert_array_equal(values, expected)
            t, _ = rec.scalars(entity, "time")
            np.testing.assert_array_equal(t, ns(r.time))
        k, value = rec.scalars(f"/moment/{s.name}/max")
        total = r.moments[0, :, s.node]
        assert value[0] == (total.max() if s.kind == "sagging" else total.min())
        assert total[k[0]] == value[0]


def test_run_recording_contact_forces_and_loss_of_contact(bump_run, run_file):
    rec, r = Recording(run_file), bump_run.result
    steps = np.arange(len(r.time))
    events = [t[0] for t in rec.column("/events", "TextLog:text", "step")[1]]
    n_episodes = 0
    for i in range(2):
        force = r.contact_forces[0, :, i]
        index, values = rec.scalars(f"/contact/axle{i + 1}/total")
        np.testing.assert_array_equal(index, steps)
        np.testing.assert_array_equal(values, force)
        lost = force <= 0
        assert lost.any()  # the case is chosen so that both axles lose contact
        index, values = rec.scalars(f"/contact/axle{i + 1}/loss_of_contact")
        np.testing.assert_array_equal(index, steps[lost])
        np.testing.assert_array_equal(values, force[lost])
        starts = np.nonzero(lost[1:] & ~lost[:-1])[0] + 1
        n_episodes += len(starts)
        assert sum(f"axle {i + 1} loses contact" in e for e in events) == len(starts)
        assert sum(f"axle {i + 1} regains contact" in e for e in events) == len(starts)
    assert n_episodes >= 2


def test_run_recording_vehicle_beam_axles_road(bump_run, run_file):
    rec, r = Recording(run_file), bump_run.result
    vehicle = bump_run.scenario.vehicle
    names = recording.vehicle_dof_names(vehicle)
    assert names == [("displacement", "body1_bounce"), ("pitch", "body1_pitch"),
                     ("displacement", "axle1_vertical"), ("displacement", "axle2_vertical")]
    for d, (group, name) in enumerate(names):
        _, values = rec.scalars(f"/vehicle/{group}/{name}")
        np.testing.assert_array_equal(values, r.vehicle_displacements[0, :, d])
    # deflected beam: about 30 frames per simulated second, true metres (float32)
    frames = recording.beam_frames(len(r.time), r.dt)
    assert frames[0] == 0 and frames[-1] == len(r.time) - 1
    assert np.all(np.diff(frames)[:-1] == round(1 / (30 * r.dt)))
    index, strips = rec.column("/world/beam", "LineStrips3D:strips", "step")
    np.testing.assert_array_equal(index, frames)
    beam = np.array([s[0] for s in strips])                              # (n_frames, n_nodes, 3)
    np.testing.assert_allclose(beam[:, :, 0], np.broadcast_to(r.x_nodes, beam.shape[:2]), rtol=1e-6)
    np.testing.assert_allclose(beam[:, :, 2], r.deflection[0][frames], rtol=1e-5, atol=1e-9)
    assert np.abs(beam[:, :, 2]).max() > 1e-4                            # it does deflect
    index, points = rec.column("/world/beam/axles", "Points3D:positions", "step")
    np.testing.assert_array_equal(index, frames)
    axles = np.array(points)                                             # (n_frames, n_axles, 3)
    np.testing.assert_allclose(axles[:, :, 0], r.axle_positions[frames], rtol=1e-6, atol=1e-5)
    _, wheels = rec.column("/world/road/wheels", "Points3D:positions", "step")
    np.testing.assert_allclose(np.array(wheels)[:, :, 2], r.road_heights[0][frames], rtol=1e-5, atol=1e-9)
    # road profile, static
    (road,) = rec.column("/world/road/profile", "LineStrips3D:strips")
    road = np.array(road[0])
    np.testing.assert_allclose(road[:, 0], bump_run.road.x, rtol=1e-6, atol=1e-5)
    np.testing.assert_allclose(road[:, 2], bump_run.road.heights[0], rtol=1e-5, atol=1e-9)
    assert road[:, 2].max() == pytest.approx(0.12, rel=1e-3)
    # exaggeration stored as a transform, the data stay in metres
    beam_scale, road_scale = recording.view_scales(bump_run)
    (scale,) = rec.column("/world/beam", "Transform3D:scale")
    assert scale[0] == [1.0, 1.0, beam_scale] and beam_scale > 100


def test_run_recording_factors_summary_and_blueprint(bump_run, run_file):
    rec = Recording(run_file)
    for name, values in bump_run.factors.values.items():
        assert rec.column("/factors", name) == [[float(values[0])]]
    (text,) = rec.column("/summary", "TextDocument:text")
    for name, values in bump_run.factors.values.items():
        assert f"| {name} | {float(values[0]):.4f} |" in text[0]
    assert "loss of contact" in text[0]
    views = rec.blueprint_views()
    origins = {origin for _, origin in views}
    assert {"/world", "/moment/C1", "/moment/C2", "/moment/B1", "/contact", "/summary", "/events"} <= origins
    assert ("3D", "/world") in views
    assert sum(cls == "TimeSeries" for cls, _ in views) == 7 and ("TimeSeries", "/shear") in views


def test_run_recording_shear_equals_the_engine(bump_run, run_file):
    from engine.factors import shear_sections

    rec, r = Recording(run_file), bump_run.result
    sections = shear_sections(bump_run.model)
    assert list(sections) == ["V0R", "V1L", "V1R", "V2L"]
    for name, node in sections.items():
        for kind, expected in (("total", r.shears[0, :, node]), ("static", r.static_shears[:, node])):
            index, values = rec.scalars(f"/shear/{name}/{kind}")
            np.testing.assert_array_equal(index, np.arange(len(r.time)))
            np.testing.assert_array_equal(values, expected)
        assert rec.column("/shear_factors", name) == [[float(bump_run.factors.shear[name].factor[0])]]


def test_a_chosen_profile_is_recorded(tmp_path):
    scenario = Scenario(load_bridge("simply-supported-15"), load_vehicle("sprung-mass"), 70 * KMH,
                        road=RoadSpec(roughness="C", seed=3), approach=5.0)
    run = run_scenario(scenario, n_profiles=2)
    path = recording.save_run_recording(run, tmp_path / "p1.rrd", profile=1)
    rec = Recording(path)
    _, values = rec.scalars("/moment/C1/total")
    np.testing.assert_array_equal(values, run.result.moments[1, :, run.model.sections[0].node])
    assert not np.array_equal(values, run.result.moments[0, :, run.model.sections[0].node])
    assert rec.column("/factors", "DAF") == [[float(run.factors.values["DAF"][1])]]
    with pytest.raises(InputError, match="profile"):
        recording.save_run_recording(run, tmp_path / "p2.rrd", profile=2)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p1.rrd"]


def test_a_moving_force_has_no_vehicle_dofs(tmp_path):
    scenario = Scenario(load_bridge("simply-supported-15"), load_vehicle("moving-force"), 80 * KMH,
                        road=RoadSpec(roughness="smooth"), approach=5.0)
    run = run_scenario(scenario)
    rec = Recording(recording.save_run_recording(run, tmp_path / "force.rrd"))
    assert not any(e.startswith("/vehicle") for e in rec.entities)
    assert [s.name for s in run.model.sections] == ["C1"]
    _, force = rec.scalars("/contact/axle1/total")
    np.testing.assert_array_equal(force, run.result.contact_forces[0, :, 0])
    assert np.all(force == run.scenario.vehicle.static_loads[0])
    assert "/contact/axle1/loss_of_contact" not in rec.entities


# ---------------------------------------------------------------------------
# sweeps
# ---------------------------------------------------------------------------
def test_sweep_recording_curves_equal_the_sweep(tiny_sweep, sweep_file):
    rec = Recording(sweep_file)
    key = sweep_recording.sweep_key(tiny_sweep)
    assert key == "continuous-2x15_2-axle_C"
    seq = np.array([5500, 7000, 8550])
    np.testing.assert_array_equal(recording.speed_sequence(tiny_sweep.speeds_kmh), seq)
    assert tiny_sweep.factor_names == ["SDAF1", "SDAF2", "FSDAF1", "FSDAF2", "HDAF", "FHDAF"]
    assert tiny_sweep.shear_names == ["V0R", "V1L", "V1R", "V2L"]
    curves = tiny_sweep.factor_names + tiny_sweep.shear_names       # the shear factors are curves too
    for name in curves:
        mean, std = tiny_sweep.mean(name), tiny_sweep.std(name)
        assert np.all(std > 0)
        base = f"/daf/{name}/{key}"
        for part, expected in (("mean", mean), ("upper", mean + std), ("lower", mean - std)):
            assert rec.timelines(f"{base}/{part}") == {"speed"}
            index, values = rec.scalars(f"{base}/{part}", "speed")
            np.testing.assert_array_equal(index, seq)
            np.testing.assert_array_equal(values, expected)
        crit = tiny_sweep.critical(name)
        index, values = rec.scalars(f"{base}/critical", "speed")
        assert list(index) == [seq[crit.index]] and list(values) == [crit.mean]
        # static 2D curves, visible on every timeline
        (strip,) = rec.column(f"/curves/{name}/{key}/mean", "LineStrips2D:strips")
        np.testing.assert_allclose(np.array(strip[0]), np.column_stack([tiny_sweep.speeds_kmh, mean]), rtol=1e-6)
        (band,) = rec.column(f"/curves/{name}/{key}/band", "LineStrips2D:strips")
        np.testing.assert_allclose(np.array(band[0])[:, 1], mean + std, rtol=1e-6)
        np.testing.assert_allclose(np.array(band[1])[:, 1], mean - std, rtol=1e-6)
        (point,) = rec.column(f"/curves/{name}/{key}/critical", "Points2D:positions")
        np.testing.assert_allclose(point, [[crit.speed_kmh, crit.mean]], rtol=1e-6)
    assert not any(e.endswith("/name") for e in rec.entities)  # one sweep: no curve names needed
    (text,) = rec.column("/summary", "TextDocument:text")
    c = tiny_sweep.critical("HDAF")
    assert f"| HDAF | {recording._speed_label(c.speed_kmh)} | {c.mean:.4f} | {c.std:.4f} | {c.worst_profile} |" in text[0]
    views = rec.blueprint_views()
    c = tiny_sweep.critical("V1L")
    assert f"| V1L | {recording._speed_label(c.speed_kmh)} | {c.mean:.4f} | {c.std:.4f} | {c.worst_profile} |" in text[0]
    assert sum(cls == "2D" for cls, _ in views) == 10 and sum(cls == "TimeSeries" for cls, _ in views) == 10
    assert {origin for cls, origin in views if cls == "TimeSeries"} == {f"/daf/{n}" for n in curves}


def test_a_study_of_several_sweeps_keeps_them_apart(tiny_sweep, tmp_path):
    other = sweep(load_bridge(BRIDGE), load_vehicle("moving-force"), "C", [55.0, 70.0], n_profiles=2, approach=5.0)
    path = sweep_recording.save_sweep_recording([tiny_sweep, other, tiny_sweep], tmp_path / "study.rrd")
    rec = Recording(path)
    keys = sweep_recording.sweep_keys([tiny_sweep, other, tiny_sweep])
    assert keys == ["continuous-2x15_2-axle_C", "continuous-2x15_moving-force_C", "continuous-2x15_2-axle_C_2"]
    for s, key in zip([tiny_sweep, other, tiny_sweep], keys):
        _, values = rec.scalars(f"/daf/HDAF/{key}/mean", "speed")
        np.testing.assert_array_equal(values, s.mean("HDAF"))
        (label,) = rec.column(f"/curves/HDAF/{key}/name", "Points2D:labels")
        assert label == [f"{s.vehicle.name}, class C"]


# ---------------------------------------------------------------------------
# critical-velocity recordings
# ---------------------------------------------------------------------------
def test_record_critical_one_file_per_factor_at_the_critical_speeds(tiny_sweep, tmp_path):
    paths = sweep_recording.record_critical(tiny_sweep, critical_runs(tiny_sweep), tmp_path)
    assert len(paths) == len(tiny_sweep.factor_names)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in paths)   # no temporary files
    speeds = {55.0: "55", 70.0: "70", 85.5: "85.5"}
    for name, path in zip(tiny_sweep.factor_names, paths):
        crit = tiny_sweep.critical(name)
        assert path.name == f"continuous-2x15_2-axle_C_{name}_{speeds[crit.speed_kmh]}kmh.rrd"
        rec = Recording(path)
        # the recorded crossing is the worst profile at the critical speed: same factor as in the sweep
        (value,) = rec.column("/factors", name)
        assert value[0] == pytest.approx(tiny_sweep.values[name][crit.index, crit.worst_profile], rel=1e-9)
        assert value[0] == pytest.approx(tiny_sweep.values[name][crit.index].max(), rel=1e-9)
        (text,) = rec.column("/summary", "TextDocument:text")
        assert f"at {crit.speed_kmh:.2f} km/h" in text[0] and f"profile {crit.worst_profile} of seed 1" in text[0]
    assert len({tiny_sweep.critical(n).speed_kmh for n in tiny_sweep.factor_names}) >= 2  # really per factor


def test_record_critical_needs_an_existing_folder(tiny_sweep, tmp_path):
    with pytest.raises(InputError, match="record-critical: folder"):
        sweep_recording.record_critical(tiny_sweep, {}, tmp_path / "missing")


# ---------------------------------------------------------------------------
# atomic writing
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_interrupted_writing_leaves_no_file(bump_run, tiny_sweep, tmp_path, monkeypatch, error):
    def fail(*args, **kwargs):
        raise error("interrupted")

    monkeypatch.setattr(recording, "log_contact", fail)
    with pytest.raises(error):
        recording.save_run_recording(bump_run, tmp_path / "run.rrd")
    monkeypatch.setattr(sweep_recording, "log_sweep", fail)
    with pytest.raises(error):
        sweep_recording.save_sweep_recording(tiny_sweep, tmp_path / "sweep.rrd")
    assert list(tmp_path.iterdir()) == []


def test_an_existing_file_is_replaced_only_when_complete(bump_run, tmp_path, monkeypatch):
    path = tmp_path / "run.rrd"
    path.write_bytes(b"previous")

    def fail(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(recording, "log_beam", fail)
    with pytest.raises(RuntimeError):
        recording.save_run_recording(bump_run, path)
    assert path.read_bytes() == b"previous" and list(tmp_path.iterdir()) == [path]


@pytest.mark.parametrize("name, message", [("run.txt", "must end in .rrd"), ("missing/run.rrd", "does not exist")])
def test_bad_paths_are_rejected(bump_run, tmp_path, name, message):
    with pytest.raises(InputError, match=message):
        recording.save_run_recording(bump_run, tmp_path / name)
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------
# the rerun command-line program accepts the files
# ---------------------------------------------------------------------------
def test_rerun_cli_verifies_and_prints_the_files(run_file, sweep_file, tmp_path):
    assert RERUN.is_file()
    result = rerun_cli(tmp_path, "rrd", "verify", str(run_file), str(sweep_file))
    assert result.returncode == 0, result.stderr
    assert "2 files verified without error" in result.stdout + result.stderr
    printed = rerun_cli(tmp_path, "rrd", "print", str(run_file))
    assert printed.returncode == 0, printed.stderr
    for entity in ("/moment/C1/total", "/contact/axle1/total", "/world/beam", "/summary", "/viewport"):
        assert f"- {entity} -" in printed.stdout
    # the check can fail: a truncated file is rejected
    broken = tmp_path / "broken.rrd"
    broken.write_bytes(run_file.read_bytes()[: run_file.stat().st_size // 2])
    assert rerun_cli(tmp_path, "rrd", "verify", str(broken)).returncode != 0


# ---------------------------------------------------------------------------
# vbi run --rrd
# ---------------------------------------------------------------------------
def test_vbi_run_rrd(capsys, tmp_path):
    path = tmp_path / "run.rrd"
    status = main(["run", "--approach", "5", "--speed", "60", "--json", "--rrd", str(path)])
    out, err = capsys.readouterr()
    assert status == 0, err
    import json

    data = json.loads(out)
    assert data["rrd"] == str(path)
    rec = Recording(path)
    for name, value in data["factors"].items():
        assert rec.column("/factors", name) == [[value]]
    assert [p.name for p in tmp_path.iterdir()] == ["run.rrd"]


@pytest.mark.parametrize("name, message", [("run.csv", "rrd: 'RUN' must end in .rrd"),
                                           ("missing/run.rrd", "rrd: folder 'FOLDER' does not exist")])
def test_vbi_run_rrd_bad_path(capsys, tmp_path, name, message):
    target = tmp_path / name
    status = main(["run", "--approach", "5", "--speed", "60", "--rrd", str(target)])
    out, err = capsys.readouterr()
    expected = message.replace("RUN", str(target)).replace("FOLDER", str(target.parent))
    assert status == 2 and err == f"vbi: error: {expected}\n" and out == ""
    assert list(tmp_path.iterdir()) == []


def test_vbi_sweep_rrd_and_record_critical(capsys, tmp_path):
    import json

    path, folder = tmp_path / "sweep.rrd", tmp_path / "critical"
    status = main(["sweep", "--speeds", "55:85:15", "--profiles", "3", "--approach", "5", "--roughness", "C",
                   "--quiet", "--json", "--rrd", str(path), "--record-critical", str(folder)])
    out, err = capsys.readouterr()
    assert status == 0, err
    data = json.loads(out)
    assert data["rrd"] == str(path)
    rec = Recording(path)
    key = "continuous-2x15_2-axle_C"
    for name, stats in data["factors"].items():
        _, values = rec.scalars(f"/daf/{name}/{key}/mean", "speed")
        np.testing.assert_allclose(values, stats["mean"], rtol=1e-12)
    # one recording per factor, each at the critical speed the sweep reported
    assert len(data["critical_recordings"]) == len(data["factors"])
    for name, file in zip(data["factors"], data["critical_recordings"]):
        speed = data["critical"][name]["speed_kmh"]
        assert Path(file).name == f"{key}_{name}_{speed:g}kmh.rrd"
        (text,) = Recording(Path(file)).column("/summary", "TextDocument:text")
        assert f"at {speed:.2f} km/h" in text[0]
    assert sorted(p.name for p in folder.iterdir()) == sorted(Path(f).name for f in data["critical_recordings"])


def test_vbi_study_rrd(capsys, tmp_path):
    import json

    config = tmp_path / "study.toml"
    config.write_text('bridges = ["simply-supported-15"]\nvehicles = ["2-axle", "moving-force"]\n'
                      'classes = ["A"]\nspeeds = "60:80:20"\nprofiles = 2\napproach = 5.0\n')
    path = tmp_path / "study.rrd"
    status = main(["study", "--config", str(config), "--out", str(tmp_path / "out"), "--quiet", "--json",
                   "--rrd", str(path)])
    out, err = capsys.readouterr()
    assert status == 0, err
    assert json.loads(out)["rrd"] == str(path)
    rec = Recording(path)
    assert {"/daf/DAF/simply-supported-15_2-axle_A/mean", "/daf/DAF/simply-supported-15_moving-force_A/mean"} \
        <= rec.entities


@pytest.mark.parametrize("option, value, message", [
    ("--rrd", "sweep.txt", "rrd: 'PATH' must end in .rrd"),
    ("--rrd", "missing/sweep.rrd", "rrd: folder 'PARENT' does not exist"),
    ("--record-critical", "missing/critical", "record-critical: folder 'PARENT' does not exist"),
])
def test_vbi_sweep_bad_recording_paths(capsys, tmp_path, option, value, message):
    target = tmp_path / value
    status = main(["sweep", "--speeds", "60", "--profiles", "2", "--approach", "5", "--quiet",
                   "--out", str(tmp_path / "out"), option, str(target)])
    out, err = capsys.readouterr()
    expected = message.replace("PATH", str(target)).replace("PARENT", str(target.parent.resolve()
                                                                           if option != "--rrd" else target.parent))
    assert status == 2 and err == f"vbi: error: {expected}\n" and out == ""
    assert list(tmp_path.iterdir()) == []      # nothing computed, nothing written


# ---------------------------------------------------------------------------
# the README's example
# ---------------------------------------------------------------------------
def test_readme_rerun_example(tmp_path, monkeypatch):
    """The Python example of the Rerun section (what it prints is compared in test_readme.py) writes
    the recordings it names, and they hold what the README says."""
    import readme_examples as rx

    readme = rx.README.read_text()
    section = readme[readme.index("## Rerun recordings"):]
    (block,) = [b for b in rx.blocks(section[:section.index("\n## ")]) if b.language == "pycon"]
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    failures, report = rx.run_pycon(block, namespace)
    assert failures == 0, report
    result = namespace["result"]
    assert (tmp_path / "sweep.rrd").is_file()
    names = sorted(p.name for p in (tmp_path / "recordings").iterdir())
    assert len(names) == len(result.factor_names) and all(f"recordings/{n}" in block.text for n in names)
    # the claims of the README text and the screenshot caption
    assert "continuous-2x15_5-axle_B_HDAF_120kmh.rrd" in names and "continuous-2x15_5-axle_B_SDAF1_90kmh.rrd" in names
    assert result.critical("HDAF").worst_profile == 7 and "120 km/h, profile 7" in readme
    rec = Recording(tmp_path / "recordings" / "continuous-2x15_5-axle_B_HDAF_120kmh.rrd")
    (text,) = rec.column("/summary", "TextDocument:text")
    assert "beam ×1000, road ×20" in text[0] and "beam ×1000, road ×20" in readme


# ---------------------------------------------------------------------------
# the console script ends its process without the interpreter's teardown
# ---------------------------------------------------------------------------
CONSOLE = ("import atexit, sys\n"
           "atexit.register(lambda: print('exit handler ran'))\n"
           "class Teardown:\n"
           "    def __del__(self):\n"
           "        print('interpreter teardown ran')\n"
           "kept = Teardown()\n"
           "from explorer.launch import console\n"
           "sys.argv = ['vbi', *sys.argv[1:]]\n"
           "console()\n")


def test_the_console_script_writes_complete_outputs_and_skips_only_the_teardown(tmp_path, capsys):
    import json
    import subprocess
    import sys

    argv = ["run", "--approach", "5", "--speed", "60", "--json"]
    proc = subprocess.run([sys.executable, "-c", CONSOLE, *argv, "--out", str(tmp_path / "script.npz"),
                           "--rrd", str(tmp_path / "script.rrd")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    script_json, handler = proc.stdout.rsplit("\n", 2)[0], proc.stdout.rsplit("\n", 2)[1]
    assert handler == "exit handler ran" and "interpreter teardown ran" not in proc.stdout
    assert main([*argv, "--out", str(tmp_path / "here.npz"), "--rrd", str(tmp_path / "here.rrd")]) == 0
    here = json.loads(capsys.readouterr().out)
    script = json.loads(script_json)
    for key in ("elapsed_s", "out", "rrd"):
        here.pop(key), script.pop(key)
    assert script == here
    with np.load(tmp_path / "script.npz") as a, np.load(tmp_path / "here.npz") as b:
        assert sorted(a.files) == sorted(b.files)
        for name in a.files:
            np.testing.assert_array_equal(a[name], b[name])
    ours, theirs = Recording(tmp_path / "script.rrd"), Recording(tmp_path / "here.rrd")
    assert ours.entities == theirs.entities and len(ours.entities) > 5
    for entity in ours.entities:
        assert sum(c.num_rows for c in ours.chunks[entity]) == sum(c.num_rows for c in theirs.chunks[entity]), entity


def test_the_console_script_keeps_argument_errors_status_2():
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", CONSOLE, "run", "--no-such-option"], capture_output=True, text=True)
    assert proc.returncode == 2 and "unrecognized arguments: --no-such-option" in proc.stderr
    assert proc.stdout == "exit handler ran\n"
