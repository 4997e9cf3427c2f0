"""`vbi sweep` and `vbi study`: outputs, equality with `vbi run`, workers/Dask identity, Ctrl-C and --resume."""

from __future__ import annotations

import csv
import json
import shutil
import re
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from explorer.cli import main
from interruptible_cli import MARKER as INTERRUPTIBLE_MARKER
from waiting import TIMEOUT_S, LineReader

ROOT = Path(__file__).resolve().parent.parent
SMALL = ["--bridge", "continuous-2x15", "--vehicle", "2-axle", "--roughness", "B", "--speeds", "70:110:40",
         "--profiles", "2", "--seed", "5", "--approach", "5", "--quiet"]


def run_cli(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def units(folder: Path) -> dict[str, dict[str, np.ndarray]]:
    """Every saved work unit: file name → arrays (without the settings)."""
    result = {}
    for path in sorted((folder / "units").glob("*.npz")):
        with np.load(path) as data:
            result[path.name] = {k: data[k] for k in data.files if k != "__settings__"}
    return result


def assert_same_units(a: dict, b: dict) -> None:
    assert a.keys() == b.keys() and a
    for name in a:
        assert a[name].keys() == b[name].keys()
        for key in a[name]:
            np.testing.assert_array_equal(a[name][key], b[name][key], err_msg=f"{name}:{key}")


def test_sweep_json_and_tables_equal_vbi_run_one_by_one(capsys, tmp_path):
    status, out, err = run_cli(capsys, "sweep", *SMALL, "--json", "--out", str(tmp_path / "s"))
    assert status == 0, err
    data = json.loads(out)
    assert data["speeds_kmh"] == [70.0, 110.0]
    names = ["SDAF1", "SDAF2", "FSDAF1", "FSDAF2", "HDAF", "FHDAF"]
    assert list(data["factors"]) == names and list(data["critical"]) == names
    assert set(data["critical"]["HDAF"]) == {"speed_kmh", "mean", "std"}
    assert set(data["locations"]) == {"max_total_sagging_x_m", "max_total_hogging_x_m"}
    assert data["n_simulations"] == 4 and data["elapsed_s"] > 0
    with open(tmp_path / "s" / "profiles.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 4
    for i, speed in enumerate(data["speeds_kmh"]):
        # profile 0 of the seed is what `vbi run --seed 5` crosses
        status, run_out, err = run_cli(capsys, "run", "--bridge", "continuous-2x15", "--vehicle", "2-axle",
                                       "--roughness", "B", "--seed", "5", "--approach", "5",
                                       "--speed", repr(speed), "--json")
        assert status == 0, err
        single = json.loads(run_out)
        row = next(r for r in rows if float(r["speed_kmh"]) == speed and r["profile"] == "0")
        for name in names:
            assert float(row[name]) == pytest.approx(single["factors"][name], rel=1e-12, abs=0)
        assert float(row["max_total_sagging_x_m"]) == single["max_total_sagging"]["x"]
        values = [float(r[name]) for r in rows if float(r["speed_kmh"]) == speed for name in ["HDAF"]]
        assert data["factors"]["HDAF"]["mean"][i] == pytest.approx(np.mean(values), rel=1e-15)
        assert data["factors"]["HDAF"]["std"][i] == pytest.approx(np.std(values, ddof=1), rel=1e-12)
    best = int(np.argmax(data["factors"]["SDAF1"]["mean"]))
    assert data["critical"]["SDAF1"] == {"speed_kmh": data["speeds_kmh"][best],
                                         "mean": data["factors"]["SDAF1"]["mean"][best],
                                         "std": data["factors"]["SDAF1"]["std"][best]}
    assert sorted(p.name for p in (tmp_path / "s").iterdir()) == [
        "critical.csv", "profiles.csv", "sweep.csv", "sweep.json", "units"]


def test_sweep_text_has_a_table_per_speed_and_critical_speeds(capsys):
    status, out, err = run_cli(capsys, "sweep", *SMALL)
    assert status == 0, err
    assert "2-axle on continuous-2x15, road class B, seed 5" in out
    assert "critical speeds" in out and "HDAF" in out
    table = [line for line in out.splitlines() if line.strip().startswith(("70.00", "110.00"))]
    assert len(table) == 2


def test_progress_bar_on_stderr_unless_quiet(capsys):
    args = [a for a in SMALL if a != "--quiet"]
    status, out, err = run_cli(capsys, "sweep", *args)
    assert status == 0 and "simulations 4/4" in err and "100%" in err
    status, out, err = run_cli(capsys, "sweep", *SMALL)
    assert status == 0 and err == ""


def test_progress_bar_count_and_percentage_are_both_simulations(capsys):
    """Units of unequal cost (40 vs 120 km/h, 3 profiles each): every frame's percentage is its count's."""
    status, out, err = run_cli(capsys, "sweep", "--speeds", "40:120:40", "--profiles", "3", "--approach", "2",
                               "--workers", "1")
    assert status == 0
    frames = re.findall(r"simulations (\d+)/(\d+) +(\d+)%", err)
    assert [(int(a), int(b)) for a, b, _ in frames][-1] == (9, 9) and len(frames) >= 4
    for done, total, percent in frames:
        assert abs(int(percent) - 100 * int(done) / int(total)) <= 0.5, (done, total, percent)
    assert "left" in err.replace("\r", "\n").splitlines()[-1]


def test_results_are_identical_with_1_or_2_workers_and_on_a_dask_cluster(capsys, tmp_path):
    distributed = pytest.importorskip("distributed")
    outputs = {}
    for label, extra in {"w1": ["--workers", "1"], "w2": ["--workers", "2"]}.items():
        status, out, err = run_cli(capsys, "sweep", *SMALL, "--json", "--out", str(tmp_path / label), *extra)
        assert status == 0, err
        outputs[label] = json.loads(out)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        status, out, err = run_cli(capsys, "sweep", *SMALL, "--json", "--out", str(tmp_path / "dask"),
                                   "--scheduler", cluster.scheduler_address)
    assert status == 0, err
    outputs["dask"] = json.loads(out)
    for label in ("w2", "dask"):
        for key in ("speeds_kmh", "factors", "critical", "locations"):
            assert outputs[label][key] == outputs["w1"][key], (label, key)
        assert_same_units(units(tmp_path / "w1"), units(tmp_path / label))
        assert (tmp_path / label / "profiles.csv").read_text() == (tmp_path / "w1" / "profiles.csv").read_text()


STUDY_TOML = """\
name = "interrupt-me"
bridges = ["simply-supported-15"]
vehicles = ["2-axle"]
classes = ["A"]
speeds = "10:58:3"
profiles = 2
approach = 2.0
"""
ENV = os.environ | {"PYTHONPATH": str(ROOT)}


def vbi(*argv: str) -> list[str]:
    return [sys.executable, "-m", "explorer.cli", *argv]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """(config file, output folder) of the study run once without interruption."""
    folder = tmp_path_factory.mktemp("uninterrupted")
    config = folder / "study.toml"
    config.write_text(STUDY_TOML)
    done = subprocess.run(vbi("study", "--config", str(config), "--out", str(folder / "out"), "--quiet"),
                          capture_output=True, text=True, env=ENV, timeout=TIMEOUT_S)
    assert done.returncode == 0, done.stderr
    return config, folder / "out"


@pytest.mark.parametrize("workers", ["1", "2"])
def test_sigint_leaves_no_partial_file_and_resume_gives_the_uninterrupted_numbers(tmp_path, workers, uninterrupted):
    """Ctrl-C part-way: the study (tests/interruptible_cli.py) announces its first saved unit and waits;
    the SIGINT is sent only after that line has been read, so it always lands mid-study."""
    config, reference = uninterrupted
    env = ENV

    out = tmp_path / "interrupted"
    process = subprocess.Popen([sys.executable, str(ROOT / "tests" / "interruptible_cli.py"), "study", "--config",
                                str(config), "--out", str(out), "--quiet", "--workers", workers],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    stderr = LineReader(process.stderr)
    try:
        stderr.wait_for(INTERRUPTIBLE_MARKER)
        process.send_signal(signal.SIGINT)
        process.wait(timeout=TIMEOUT_S)    # stdout stays empty (--quiet, no --json): no pipe can fill
    finally:
        process.kill()
    stdout = process.stdout.read()
    stderr = stderr.read_all()
    assert process.returncode == 130, stderr
    assert "interrupted" in stderr and "--resume" in stderr and "Traceback" not in stderr and stdout == ""
    saved = sorted((out / "units").glob("*.npz"))
    assert len(saved) == 1  # interrupted right after the first unit of 17
    assert sorted(p.name for p in out.iterdir()) == ["units"]  # no report, no table, no temporary file
    assert not [p for p in (out / "units").iterdir() if not p.name.endswith(".npz")]
    for path in saved:
        with np.load(path) as data:
            names = [str(name) for name in data["__names__"]]
            assert {"A/DAF", "A/FDAF"} <= set(names) and data["values"].shape == (len(names), 2)

    resumed = subprocess.run(vbi("study", "--config", str(config), "--out", str(out), "--quiet", "--resume",
                                 "--json"), capture_output=True, text=True, env=env, timeout=TIMEOUT_S)
    assert resumed.returncode == 0, resumed.stderr
    for name in ("factors.csv", "locations.csv", "critical.csv"):
        assert (out / name).read_text() == (reference / name).read_text(), name
    assert_same_units(units(reference), units(out))
    report = (out / "report.md").read_text()
    assert f"({len(saved)} work units taken from the resume store)" in report
    assert json.loads(resumed.stdout)["sweeps"] == json.loads((reference / "study.json").read_text())["sweeps"]


def test_study_writes_report_tables_json_and_figures(capsys, tmp_path):
    config = tmp_path / "two.toml"
    config.write_text('bridges = ["simply-supported-15", "continuous-2x15"]\nvehicles = ["2-axle"]\n'
                      'classes = ["A", "B"]\nspeeds = "80:100:20"\nprofiles = 2\napproach = 2.0\n')
    out = tmp_path / "study"
    status, stdout, err = run_cli(capsys, "study", "--config", str(config), "--out", str(out), "--quiet")
    assert status == 0, err
    report = (out / "report.md").read_text()
    for title in ("## Simply supported beam `simply-supported-15`",
                  "## Continuous beam `continuous-2x15`: sagging (mid-spans)",
                  "## Continuous beam `continuous-2x15`: hogging (internal supports)"):
        assert title in report
    assert "| 2-axle | FDAF |" in report and "| 2-axle | FSDAF2 |" in report and "| 2-axle | FHDAF |" in report
    data = json.loads((out / "study.json").read_text())
    sweeps = {(s["scenario"]["bridge"], s["scenario"]["roughness"]): s for s in data["sweeps"]}
    hdaf = sweeps[("continuous-2x15", "B")]["critical"]["HDAF"]
    assert f"| {hdaf['mean']:.4f} | {hdaf['std']:.4f} | {hdaf['speed_kmh']:.2f} |" in report
    with open(out / "factors.csv") as handle:
        rows = list(csv.DictReader(handle))
    # (2 factors + 2 shear factors simply supported, 6 + 4 continuous) x 2 classes x 2 speeds
    assert len(rows) == (2 + 2) * 2 * 2 + (6 + 4) * 2 * 2
    row = next(r for r in rows if r["bridge"] == "continuous-2x15" and r["roughness"] == "B"
               and r["factor"] == "HDAF" and float(r["speed_kmh"]) == 80.0)
    assert float(row["mean"]) == sweeps[("continuous-2x15", "B")]["factors"]["HDAF"]["mean"][0]
    shear = next(r for r in rows if r["bridge"] == "continuous-2x15" and r["roughness"] == "A"
                 and r["factor"] == "V1L" and float(r["speed_kmh"]) == 100.0)
    assert float(shear["mean"]) == sweeps[("continuous-2x15", "A")]["shear"]["V1L"]["mean"][1]
    v1l = sweeps[("continuous-2x15", "A")]["shear_critical"]["V1L"]
    assert "## Shear next to the supports: `continuous-2x15`" in report
    assert f"| 2-axle | V1L | {v1l['mean']:.4f} | {v1l['std']:.4f} | {v1l['speed_kmh']:.2f} |" in report
    figures = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert len(figures) == 2 + 1 + 1 + 6 + 1 + 1 and "continuous-2x15_max_moment_x.png" in figures
    assert "continuous-2x15_shear.png" in figures
    assert all((out / "figures" / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for f in figures)
    assert all(f"(figures/{f})" in report for f in figures)


def test_study_without_matplotlib_says_how_to_get_the_figures(capsys, tmp_path, monkeypatch):
    from explorer import study_figures

    monkeypatch.setattr(study_figures, "have_matplotlib", lambda: False)
    config = tmp_path / "one.toml"
    config.write_text('bridges = ["simply-supported-15"]\nvehicles = ["moving-force"]\nclasses = ["A"]\n'
                      'speeds = [100]\nprofiles = 1\napproach = 1.0\n')
    status, out, err = run_cli(capsys, "study", "--config", str(config), "--out", str(tmp_path / "o"), "--quiet")
    assert status == 0, err
    report = (tmp_path / "o" / "report.md").read_text()
    assert "matplotlib is not installed" in report and "vbi-explorer[plots]" in report and "--resume" in report
    assert not (tmp_path / "o" / "figures").exists()


def test_study_overrides_reduce_the_paper_study(capsys, tmp_path):
    status, out, err = run_cli(capsys, "study", "--paper", "--profiles", "1", "--speeds", "120", "--out",
                               str(tmp_path / "p"), "--quiet", "--json")
    assert status == 0, err
    data = json.loads(out)
    assert data["study"]["bridges"] == ["simply-supported-15", "continuous-2x15"]
    assert data["study"]["n_profiles"] == 1 and data["study"]["speeds_kmh"] == [120.0]
    assert data["n_simulations"] == 8 and len(data["sweeps"]) == 8


@pytest.mark.parametrize("argv, message", [
    (["sweep", "--speeds", "10:5:1"], "speeds: need START <= STOP"),
    (["sweep", "--speeds", "fast"], "speeds: expected START:STOP:STEP"),
    (["sweep", "--profiles", "0"], "profiles: must be an integer >= 1, got 0"),
    (["sweep", "--profiles", "-4"], "profiles: must be an integer >= 1, got -4"),
    (["sweep", "--roughness", "F"], "roughness: unknown value 'F' (choose from smooth, A, B, C, D, E)"),
    (["sweep", "--workers", "0"], "workers: must be an integer >= 1"),
    (["sweep", "--resume"], "resume: needs --out DIR"),
    (["sweep", "--scheduler", "tcp://127.0.0.1:9", "--scheduler-timeout", "0.5"], "scheduler: cannot reach"),
    (["sweep", "--scheduler", "no-port"], "scheduler: expected an address such as tcp://127.0.0.1:8786"),
    (["study", "--paper", "--profiles", "0"], "profiles: must be an integer >= 1"),
    (["study", "--paper", "--speeds", "1:2:3:4"], "speeds: expected START:STOP:STEP"),
    (["study", "--paper", "--scheduler", "tcp://127.0.0.1:9", "--scheduler-timeout", "0.5"], "scheduler: cannot reach"),
    (["study"], "study: choose --paper or --config"),
    (["sweep", "--integrator", "newmark", "--theta", "1.4"], "theta: --theta applies only with --integrator wilson"),
    (["sweep", "--roughness", "smooth", "--seed", "3"],
     "seed: --seed applies only to a rough road, not with --roughness smooth"),
    (["sweep", "--scheduler-timeout", "5"], "scheduler-timeout: --scheduler-timeout applies only with --scheduler"),
    (["study", "--paper", "--scheduler-timeout", "5"],
     "scheduler-timeout: --scheduler-timeout applies only with --scheduler"),
    (["sweep", "--modes", "0"], "modes: must be >= 1, got 0"),
    (["sweep", "--modes", "abc"], "modes: must be all, auto or a whole number of modes >= 1, got 'abc'"),
    (["sweep", "--contact", "sticky"], "contact: unknown model 'sticky'"),
    (["study", "--paper", "--modes", "-3"], "modes: must be >= 1, got -3"),
    (["study", "--paper", "--modes", "61"], "modes: 61 is more than the 60 modes of bridge 'simply-supported-15'"),
    (["study", "--paper", "--contact", "sticky"], "contact: unknown model 'sticky'"),
])
def test_bad_input_is_one_line_exit_2_and_nothing_written(capsys, tmp_path, argv, message):
    out = tmp_path / "out"
    extra = ["--out", str(out)] if "--resume" not in argv else []
    status, stdout, err = run_cli(capsys, *argv, *extra)
    assert status == 2
    assert err.startswith("vbi: error: ") and message in err and err.count("\n") == 1, err
    assert not out.exists() and stdout == ""


def test_study_toml_with_theta_for_newmark_is_rejected(capsys, tmp_path):
    config = tmp_path / "newmark.toml"
    config.write_text('bridges = ["continuous-2x15"]\nvehicles = ["2-axle"]\nclasses = ["A"]\n'
                      'integrator = "newmark"\ntheta = 1.4\n')
    status, out, err = run_cli(capsys, "study", "--config", str(config), "--out", str(tmp_path / "o"))
    assert status == 2 and out == ""
    assert err == ("vbi: error: study newmark.toml: theta applies only with integrator = \"wilson\", "
                   "got integrator = 'newmark'\n")
    assert not (tmp_path / "o").exists()


def test_study_toml_with_an_unknown_key_is_rejected_before_anything_is_written(capsys, tmp_path):
    config = tmp_path / "typo.toml"
    config.write_text('bridges = ["continuous-2x15"]\nvehicles = ["2-axle"]\nclasses = ["A"]\nprofils = 3\n')
    status, out, err = run_cli(capsys, "study", "--config", str(config), "--out", str(tmp_path / "o"))
    assert status == 2 and err.count("\n") == 1
    assert err == ("vbi: error: study typo.toml: unknown key 'profils' (allowed: name, bridges, vehicles, classes, "
                   "speeds, profiles, seed, approach, dt, integrator, theta, modes, contact)\n")
    assert not (tmp_path / "o").exists()


def _truncate(path):
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _flip_a_byte(path):
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))


def _empty(path):
    path.write_bytes(b"")


def _rewrite(path, change):
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    for key in arrays:
        if not key.startswith("__"):
            arrays[key] = change(arrays[key])
    np.savez(path, **arrays)


CORRUPTIONS = {
    "truncated": _truncate,
    "a flipped byte": _flip_a_byte,
    "empty": _empty,
    "wrong dtype": lambda path: _rewrite(path, lambda a: a.astype(np.float32)),
    "scaled values": lambda path: _rewrite(path, lambda a: a * 10.0),      # a valid file with the old digest
}


@pytest.mark.parametrize("kind", list(CORRUPTIONS))
def test_resume_detects_a_corrupt_unit_recomputes_it_and_gives_the_same_numbers(capsys, tmp_path, kind):
    reference = tmp_path / "reference"
    status, out, err = run_cli(capsys, "sweep", *SMALL, "--out", str(reference), "--workers", "1")
    assert status == 0, err
    resumed = tmp_path / "resumed"
    shutil.copytree(reference, resumed)
    victim = sorted((resumed / "units").glob("*.npz"))[0]
    CORRUPTIONS[kind](victim)
    status, out, err = run_cli(capsys, "sweep", *SMALL, "--out", str(resumed), "--workers", "1", "--resume")
    assert status == 0, err
    assert err == f"vbi: unit {victim.name}: corrupt, recomputed\n"
    assert_same_units(units(reference), units(resumed))               # the recomputed file replaced the bad one
    for name in ("sweep.csv", "critical.csv", "profiles.csv"):
        assert (resumed / name).read_text() == (reference / name).read_text(), name
    # an intact store is taken as it is: nothing recomputed, nothing reported
    status, out, err = run_cli(capsys, "sweep", *SMALL, "--out", str(resumed), "--workers", "1", "--resume")
    assert status == 0 and err == ""


def test_ctrl_c_while_drawing_figures_leaves_no_partial_folder(capsys, tmp_path, monkeypatch):
    """The figures are drawn into a temporary folder that replaces figures/ whole when complete."""
    from explorer import study_figures

    config = tmp_path / "one.toml"
    config.write_text('bridges = ["simply-supported-15"]\nvehicles = ["moving-force"]\nclasses = ["A"]\n'
                      'speeds = [100]\nprofiles = 1\napproach = 1.0\n')
    out = tmp_path / "o"
    status, _, err = run_cli(capsys, "study", "--config", str(config), "--out", str(out), "--quiet")
    assert status == 0, err
    before = {p.name: p.read_bytes() for p in (out / "figures").iterdir()}
    assert before
    real_save, saved = study_figures._save, []

    def save_once_then_interrupt(fig, path):
        if saved:
            raise KeyboardInterrupt
        saved.append(path)
        real_save(fig, path)

    monkeypatch.setattr(study_figures, "_save", save_once_then_interrupt)
    status, _, err = run_cli(capsys, "study", "--config", str(config), "--out", str(out), "--quiet", "--resume")
    assert status == 130 and saved                                 # one figure was drawn, then Ctrl-C
    assert saved[0].parent != out / "figures"                      # ... elsewhere than in figures/
    assert {p.name: p.read_bytes() for p in (out / "figures").iterdir()} == before
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == []


def test_a_study_without_recordings_does_not_import_rerun(tmp_path):
    """rerun takes about 0.4 s to import; a study that writes no recording must not pay for it, neither
    before its workers start nor at the end (``--rrd`` and ``--record-critical`` import it)."""
    script = ("import sys\nfrom explorer.cli import main\n"
              f"main(['study', '--paper', '--profiles', '1', '--speeds', '60', '--workers', '1', '--quiet', "
              f"'--out', {str(tmp_path / 'out')!r}])\n")
    wrapper = f"import sys\ntry:\n    exec({script!r})\nexcept SystemExit:\n    pass\nprint('rerun' in sys.modules)\n"
    process = subprocess.run([sys.executable, "-c", wrapper], capture_output=True, text=True, check=True,
                             cwd=Path(__file__).resolve().parents[1])
    assert process.stdout.strip().splitlines()[-1] == "False", process.stdout


def _figures_of_a_small_study(tmp_path, name):
    """The figures of a two-bridge study (12 of them: the paper's bridges, one vehicle, one speed, one profile)."""
    from engine.presets import load_bridge, load_vehicle
    from engine.study_spec import StudySpec, run_study
    from explorer import study_figures

    spec = StudySpec(bridges=(load_bridge("simply-supported-15"), load_bridge("continuous-2x15")),
                     vehicles=(load_vehicle("2-axle"),), classes=("A",),
                     speeds_kmh=(60.0, 90.0), n_profiles=2, approach=1.0)
    study = run_study(spec, workers=1)
    written = study_figures.write_figures(study, tmp_path / name)
    return written, {p.name: p.read_bytes() for p in (tmp_path / name).iterdir()}


@pytest.mark.skipif(not sys.platform.startswith("linux") or len(os.sched_getaffinity(0)) < 2, reason="needs fork and 2 cores")
def test_figures_drawn_beside_a_helper_equal_those_drawn_alone_and_a_failed_helper_is_made_up_for(tmp_path, monkeypatch):
    from explorer import study_figures

    marker = tmp_path / "helper-ran"
    real_draw_jobs = study_figures._draw_jobs

    def marked(plt, jobs, folder):                   # runs in the forked helper only
        marker.write_text(str(len(jobs)))
        real_draw_jobs(plt, jobs, folder)

    monkeypatch.setattr(study_figures, "_draw_jobs", marked)
    written, helped = _figures_of_a_small_study(tmp_path, "helped")
    assert marker.read_text() == str(len(written) // 2) and len(written) == len(helped) > 2
    monkeypatch.setattr(study_figures, "_can_fork", lambda: False)
    alone_written, alone = _figures_of_a_small_study(tmp_path, "alone")
    assert [w.split("/")[1] for w in alone_written] == [w.split("/")[1] for w in written]
    assert alone == helped                            # the same PNG bytes

    def failing(plt, jobs, folder):
        raise RuntimeError("the helper fails")

    monkeypatch.setattr(study_figures, "_can_fork", lambda: True)
    monkeypatch.setattr(study_figures, "_draw_jobs", failing)
    _, made_up = _figures_of_a_small_study(tmp_path, "made-up")
    assert made_up == helped


@pytest.mark.skipif(not sys.platform.startswith("linux") or len(os.sched_getaffinity(0)) < 2, reason="needs fork and 2 cores")
def test_a_hung_figure_helper_is_stopped_and_its_half_written_file_not_kept(tmp_path, monkeypatch):
    from explorer import study_figures

    monkeypatch.setattr(study_figures, "_can_fork", lambda: False)
    _, alone = _figures_of_a_small_study(tmp_path, "alone")

    def hang(plt, jobs, folder):                       # the helper writes half a file, then never finishes
        (folder / f".{jobs[0][0]}.half.tmp").write_bytes(b"half")
        signal.pause()

    monkeypatch.setattr(study_figures, "_can_fork", lambda: True)
    monkeypatch.setattr(study_figures, "_draw_jobs", hang)
    monkeypatch.setattr(study_figures, "HELPER_TIMEOUT", 0.2)      # the hang is certain: no race with it
    _, made_up = _figures_of_a_small_study(tmp_path, "made-up")
    assert made_up == alone and not list((tmp_path / "made-up").glob(".*"))
