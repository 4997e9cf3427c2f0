"""The ``vbi`` command: output contents, files written, and every bad input rejected cleanly."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from explorer.cli import main

FAST = ["--approach", "5", "--speed", "60"]


def run_cli(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_run_json_has_the_documented_fields(capsys):
    status, out, err = run_cli(capsys, "run", *FAST, "--json")
    assert status == 0, err
    data = json.loads(out)
    assert set(data["factors"]) == {"SDAF1", "SDAF2", "FSDAF1", "FSDAF2", "HDAF", "FHDAF"}
    assert set(data["sections"]) == {"C1", "C2", "B1"}
    c1, b1 = data["sections"]["C1"], data["sections"]["B1"]
    assert c1["x"] == 7.5 and b1["x"] == 15.0
    assert data["factors"]["SDAF1"] == pytest.approx(c1["total_max_moment"] / c1["static_max_moment"])
    assert data["factors"]["HDAF"] == pytest.approx(b1["total_max_moment"] / b1["static_max_moment"])
    # full-length factors are never below the section factors
    assert data["factors"]["FSDAF1"] >= data["factors"]["SDAF1"]
    assert data["factors"]["FHDAF"] >= data["factors"]["HDAF"]
    assert data["max_total_hogging"]["value"] >= b1["total_max_moment"]
    assert len(data["contact"]["min_total_force"]) == 2
    assert data["bridge"]["frequencies_hz"][0] == pytest.approx(5.65, abs=0.02)
    assert len(data["vehicle"]["frequencies_hz"]) == 4
    assert data["elapsed_s"] > 0
    assert c1["max_deflection"] > 0  # downward positive


def test_simply_supported_reports_daf_and_fdaf(capsys):
    status, out, _ = run_cli(capsys, "run", "--bridge", "simply-supported-15", *FAST, "--json")
    assert status == 0
    data = json.loads(out)
    assert list(data["factors"]) == ["DAF", "FDAF"]
    assert list(data["sections"]) == ["C1"]


def test_three_spans_name_every_support(capsys):
    status, out, _ = run_cli(capsys, "info", "--bridge", "continuous-3x15", "--json")
    assert status == 0
    assert list(json.loads(out)["sections"]) == ["C1", "C2", "C3", "B1", "B2"]
    status, out, _ = run_cli(capsys, "run", "--bridge", "continuous-3x15", *FAST, "--json")
    assert {"HDAF1", "HDAF2", "FHDAF1", "FHDAF2", "SDAF3"} <= set(json.loads(out)["factors"])


def test_info_static_maxima_match_run(capsys):
    _, out_info, _ = run_cli(capsys, "info", "--json")
    _, out_run, _ = run_cli(capsys, "run", *FAST, "--json")
    info, run = json.loads(out_info), json.loads(out_run)
    for name, section in info["sections"].items():
        assert section["static_max_moment"] == pytest.approx(run["sections"][name]["static_max_moment"], rel=1e-12)
    assert info["vehicle"]["frequencies_hz"] == run["vehicle"]["frequencies_hz"]


def test_readable_summary(capsys):
    status, out, _ = run_cli(capsys, "run", *FAST)
    assert status == 0
    assert "SDAF1" in out and "min contact force" in out and "km/h" in out


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_out_writes_the_histories(capsys, tmp_path, suffix):
    path = tmp_path / f"run{suffix}"
    status, out, err = run_cli(capsys, "run", *FAST, "--json", "--out", str(path))
    assert status == 0, err
    data = json.loads(out)
    if suffix == ".npz":
        with np.load(path) as arrays:
            moments, x = arrays["moments"], arrays["x_nodes"]
            node = int(np.argmin(np.abs(x - 15.0)))
            assert -moments[:, node].min() == pytest.approx(data["sections"]["B1"]["total_max_moment"], rel=1e-12)
            assert arrays["contact_forces"].min(axis=0) == pytest.approx(data["contact"]["min_total_force"])
    else:
        header = path.read_text().splitlines()[0].split(",")
        table = np.loadtxt(path, delimiter=",", skiprows=1)
        column = header.index("moment_N_m_x7.5")
        assert table[:, column].max() == pytest.approx(data["sections"]["C1"]["total_max_moment"], rel=1e-8)
        assert header[0] == "time_s" and table.shape[1] == len(header)
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary file left



def test_unilateral_run_reports_each_axles_lift_offs_as_its_histories_show(capsys, tmp_path):
    """A 10 cm, 2 m bump at 100 km/h throws both wheels of the 2-axle truck off the road; the JSON
    intervals are exactly the runs of steps the written histories flag as out of contact."""
    bump = ["--vehicle", "2-axle", "--speed", "100", "--approach", "5", "--bump", "0.1", "2.0", "--shape-at", "3"]
    path = tmp_path / "run.npz"
    status, out, err = run_cli(capsys, "run", *bump, "--contact", "unilateral", "--json", "--out", str(path))
    assert status == 0, err
    contact = json.loads(out)["contact"]
    assert contact["model"] == "unilateral" and contact["loss_of_contact"] and contact["unsettled_steps"] == 0
    assert len(contact["lift_off"]) == 2 and all(contact["lift_off"])
    with np.load(path) as arrays:
        time, flags = arrays["time"], arrays["in_contact"]
        positions, forces = arrays["axle_positions"], arrays["contact_forces"]
    assert np.all(forces[flags == 0] == 0.0) and forces.min() == 0.0
    for axle, intervals in enumerate(contact["lift_off"]):
        off = np.flatnonzero(flags[:, axle] == 0)
        starts = off[np.r_[True, np.diff(off) > 1]]
        assert [item["t_start"] for item in intervals] == pytest.approx(list(time[starts]), abs=1e-12)
        for item in intervals:
            assert set(item) == {"t_start", "t_end", "x_start", "x_end", "duration", "max_gap"}
            assert item["duration"] == pytest.approx(item["t_end"] - item["t_start"]) and item["duration"] > 0
            assert item["x_start"] == pytest.approx(np.interp(item["t_start"], time, positions[:, axle]))
            assert 2.0 <= item["x_start"] <= 6.0 and 0.0 < item["max_gap"] < 0.1
    status, out, _ = run_cli(capsys, "run", *bump, "--json")
    bilateral = json.loads(out)["contact"]
    assert bilateral["lift_off"] == [[], []] and bilateral["model"] == "bilateral"
    assert min(bilateral["min_total_force"]) < 0  # the bilateral tyre pulls: the reason for the option
    status, out, _ = run_cli(capsys, "run", *bump, "--contact", "unilateral")
    assert "lift-off: axle 1 1x" in out and "axle 2 1x" in out

def test_profile_csv_and_bump(capsys, tmp_path):
    x = np.arange(-30.0, 60.0, 0.05)
    csv = tmp_path / "road.csv"
    np.savetxt(csv, np.column_stack([x, 0.002 * np.sin(x)]), delimiter=",", header="x,height", comments="")
    status, out, err = run_cli(capsys, "run", *FAST, "--profile", str(csv), "--json")
    assert status == 0, err
    assert "road.csv" in json.loads(out)["scenario"]["road"]
    status, out, _ = run_cli(capsys, "run", *FAST, "--bump", "0.03", "1.0", "--shape-at", "3", "--json")
    assert status == 0
    assert "bump" in json.loads(out)["scenario"]["road"]


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


GOOD_BRIDGE = """spans = [15.0]
element_length = 0.5
E = 35e9
I = 0.5273
mass_per_length = 28125.0
damping_ratio = 0.03
"""


ONE_AXLE_BODY = """[[bodies]]
mass = 2e4
pitch_inertia = 1e5
x_cg = 2.0

[[axles]]
offset = 0.0
body = 1
static_load = 1e5
unsprung_mass = 700.0
suspension_stiffness = 4e5
suspension_damping = 1e4
tyre_stiffness = 1.75e6
tyre_damping = 3e3
"""
TWO_AXLES = ONE_AXLE_BODY + """
[[axles]]
offset = 4.0
body = 1
static_load = 1.2e5
unsprung_mass = 700.0
suspension_stiffness = 4e5
suspension_damping = 1e4
tyre_stiffness = 2e6
tyre_damping = 3e3
"""


def bad_inputs(tmp_path):
    """(argv, text that the error line must contain)."""
    counter = iter(range(1000))

    def bridge(text):
        return write(tmp_path, f"bridge{next(counter)}.toml", text)

    def vehicle(text):
        return write(tmp_path, f"vehicle{next(counter)}.toml", text)

    cases = [
        (["run", "--speed", "0"], "speed"),
        (["run", "--speed", "-10"], "speed"),
        (["run", "--speed", "fast"], "speed"),
        (["run", "--speed", "nan"], "speed"),
        (["run", "--speed", "inf"], "speed"),
        (["run", "--speed", "-1e3"], "speed: must be > 0 km/h, got -1000"),     # read as a value, not an option
        (["run", "--bridge", "no-such-bridge"], "no-such-bridge"),
        (["run", "--vehicle", "7-axle"], "7-axle"),
        (["run", "--bridge", str(tmp_path / "missing.toml")], "does not exist"),
        (["run", "--bridge", bridge("spans = [15.0\n")], "parse"),
        (["run", "--bridge", bridge(GOOD_BRIDGE.replace("damping_ratio = 0.03\n", ""))], "damping_ratio"),
        (["run", "--bridge", bridge(GOOD_BRIDGE.replace("damping_ratio", "dampin_ratio"))], "dampin_ratio"),
        (["run", "--bridge", bridge(GOOD_BRIDGE.replace("[15.0]", "[15.2]"))], "span 1"),
        (["run", "--bridge", bridge(GOOD_BRIDGE.replace("[15.0]", "[-15.0]"))], "span 1"),
        (["run", "--bridge", bridge(GOOD_BRIDGE.replace("E = 35e9", "E = 0"))], "E"),
        (["run", "--bridge", bridge(GOOD_BRIDGE.replace("I = 0.5273", "I = -1"))], "I"),
        (["run", "--bridge", bridge(GOOD_BRIDGE.replace("28125.0", "0.0"))], "mass_per_length"),
        (["run", "--bridge", bridge(GOOD_BRIDGE.replace("0.03", "1.0"))], "damping_ratio"),
        (["run", "--bridge", bridge(GOOD_BRIDGE.replace("0.03", "-0.1"))], "damping_ratio"),
        (["run", "--vehicle", vehicle('model = "sprung-mass"\nm = 0\nk = 1e6\nc = 1e3\n')], "m"),
        (["run", "--vehicle", vehicle('model = "sprung-mass"\nm = 1e4\nk = -1\nc = 1e3\n')], "k"),
        (["run", "--vehicle", vehicle('model = "moving-force"\nP = 1e5\nspeed = 3\n')], "speed"),
        (["run", "--vehicle", vehicle('model = "moving-force"\n')], "P"),
        (["run", "--roughness", "F"], "roughness"),
        (["run", "--dt", "0"], "dt"),
        (["run", "--dt", "-0.001"], "dt"),
        # a step whose scheme coefficients (1/Δt², Δt², …) do not fit in a double
        (["run", "--dt", "1e-300", "--allow-coarse"], "dt: 1e-300 s is out of the range whose scheme coefficients"),
        (["run", "--dt", "1e300", "--allow-coarse"], "dt: 1e+300 s is out of the range whose scheme coefficients"),
        (["sweep", "--dt", "1e-300", "--speeds", "60", "--profiles", "1"], "dt: 1e-300 s is out of the range"),
        # supports or damage that leave the stiffness matrix singular to working precision
        (["run", "--support-stiffness", "1e-4"],
         "support_stiffness: 0.0001 N/m (support 1): the bridge's stiffness matrix is singular to working precision"),
        (["run", "--support-stiffness", "1e-200,1e-300,1e-250"], "support_stiffness: 1e-300 N/m (support 2): "),
        (["run", "--damage", "6:8:1e-20"], "damage 1: factor 1e-20: the bridge's stiffness matrix is singular"),
        (["info", "--damage", "6:8:0.5", "--damage", "10:11:1e-20"], "damage 2: factor 1e-20: "),
        (["sweep", "--support-stiffness", "1e-300", "--speeds", "60", "--profiles", "1"], "support_stiffness: 1e-300"),
        (["run", "--theta", "1.3"], "theta"),
        (["run", "--integrator", "euler"], "integrator"),
        (["run", "--approach", "-1"], "approach"),
        (["run", "--seed", "one"], "seed"),
        (["run", "--profile", str(tmp_path / "none.csv")], "profile"),
        (["run", "--profile", write(tmp_path, "bad.csv", "x,height\n0,0\n1,abc\n")], "bad.csv"),
        (["run", "--profile", write(tmp_path, "short.csv", "x,height\n0,0\n1,0.001\n")], "covers"),
        (["run", "--out", str(tmp_path / "no-such-dir" / "run.csv")], "no-such-dir"),
        (["run", "--out", str(tmp_path / "run.txt")], "out"),
        (["run", "--bogus-option"], "bogus"),
        (["run", "--modes", "0"], "modes: must be >= 1, got 0"),
        (["run", "--modes", "-3"], "modes: must be >= 1, got -3"),
        (["run", "--modes", "abc"], "modes: must be all, auto or a whole number of modes >= 1, got 'abc'"),
        (["run", "--modes", "2.5"], "modes: "),
        (["run", "--modes", "120"], "modes: 120 is more than the 119 modes of bridge 'continuous-2x15'"),
        (["run", "--contact", "sticky"], "contact: unknown model 'sticky' (choose from bilateral, unilateral)"),
        (["run", "--contact", "sticky", "--out", str(tmp_path / "run.csv")], "contact"),
        (["run", "--shape-at", "3"], "shape-at: --shape-at applies only with --bump or --ramp"),
        (["run", "--bump", "0.05", "1", "--roughness", "C"], "roughness: --roughness applies only to a random road, not with --bump"),
        (["run", "--ramp", "0.05", "1", "--seed", "4"], "seed: --seed applies only to a random road, not with --ramp"),
        (["run", "--integrator", "newmark", "--theta", "1.4"], "theta: --theta applies only with --integrator wilson"),
        (["run", "--roughness", "smooth", "--seed", "3"],
         "seed: --seed applies only to a rough road, not with --roughness smooth"),
        # bodies, axles and spans are counted from 1, as `body = 1` in the TOML and the reports do
        (["run", "--vehicle", vehicle(ONE_AXLE_BODY)], "body 1: a body needs at least two axles to fix its pitch, got 1"),
        (["run", "--vehicle", vehicle(TWO_AXLES.replace("tyre_stiffness = 2e6", "tyre_stiffness = -1"))],
         "axle 2: tyre_stiffness: must be > 0"),
        (["run", "--vehicle", vehicle(TWO_AXLES.replace("body = 1\nstatic_load = 1.2e5", "body = 2\nstatic_load = 1.2e5"))],
         "axle 2: body: must be a body number 1..1, got 2"),
        (["run", "--bridge", bridge(GOOD_BRIDGE.replace("[15.0]", "[15.0, 15.2]"))], "span 2: 15.2 m is not a whole multiple"),
    ]
    return cases


def test_every_bad_input_is_one_clear_line_with_status_2(capsys, tmp_path):
    for argv, needle in bad_inputs(tmp_path):
        before = sorted(p.name for p in tmp_path.iterdir())
        status, out, err = run_cli(capsys, *argv)
        assert status == 2, (argv, out, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1, (argv, err)
        assert lines[0].startswith("vbi: error: ") and needle in lines[0], (argv, err)
        assert "Traceback" not in err and out == ""
        assert sorted(p.name for p in tmp_path.iterdir()) == before, argv  # nothing written


def test_console_script_exit_status_and_no_traceback():
    proc = subprocess.run([sys.executable, "-m", "explorer.cli", "run", "--speed", "-5"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "vbi: error: speed: must be > 0 km/h, got -5"


def test_non_finite_result_fails_loudly(capsys, monkeypatch):
    import engine.simulation as simulate

    class Poisoned(simulate.Histories):
        def add(self, row, n, out):
            super().add(row, n, out)
            self.contact_forces[..., 0] = np.nan

    monkeypatch.setattr(simulate, "Histories", Poisoned)
    status, out, err = run_cli(capsys, "run", *FAST, "--json")
    assert status == 1 and out == ""
    assert "NaN" in err and "Traceback" not in err


def test_version(capsys):
    import importlib.metadata

    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out == f"vbi {importlib.metadata.version('vbi-explorer')}\n"


def _subparsers():
    from explorer.cli import build_parser

    return build_parser()._subparsers._group_actions[0].choices


def test_every_subcommand_has_a_description_and_every_value_a_meaningful_metavar():
    subparsers = _subparsers()
    assert set(subparsers) == {"info", "run", "sweep", "study", "bench", "verify", "explore"}
    for name, parser in subparsers.items():
        assert parser.description and len(parser.description) > 40, name
        for action in parser._actions:
            if action.option_strings and action.nargs != 0:
                # argparse's fallback metavar is the option's name in capitals (--shape-at SHAPE_AT)
                assert action.metavar is not None or action.choices is not None, (name, action.option_strings)


def test_roughness_and_integrator_list_their_choices_and_accept_any_case(capsys):
    for name in ("run", "sweep"):
        options = {o: a for a in _subparsers()[name]._actions for o in a.option_strings}
        assert list(options["--roughness"].choices) == ["smooth", "A", "B", "C", "D", "E"]
        assert list(options["--integrator"].choices) == ["wilson", "newmark"]
    status, out, err = run_cli(capsys, "run", *FAST, "--roughness", "c", "--json")
    assert status == 0 and json.loads(out)["scenario"]["road"].startswith("ISO 8608 class C")
    status, out, err = run_cli(capsys, "run", "--integrator", "euler")
    assert status == 2 and err == "vbi: error: integrator: unknown value 'euler' (choose from wilson, newmark)\n"


def test_negative_numbers_in_exponent_form_are_values_of_their_options():
    """``--acceleration -2.5e-1`` (braking) is read as ``-0.25`` as ``--acceleration -0.25`` is; a negative number
    where no option takes one is still an unrecognised argument."""
    from engine.errors import InputError
    from explorer.cli import build_parser

    for text in ("-0.25", "-2.5e-1", "-2.5E-1", "-.25", "-25e-2"):
        args = build_parser().parse_args(["run", "--acceleration", text])
        assert float(args.acceleration) == -0.25, text
    with pytest.raises(InputError, match="unrecognized arguments: -1e3"):
        build_parser().parse_args(["run", "-1e3"])
