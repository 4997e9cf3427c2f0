"""Speed sweeps and studies from Python: equal to single runs, crawl limits, resume store, validation."""

from __future__ import annotations

import json

import numpy as np
import pytest

from engine.bridge import build_bridge_model
from engine.errors import InputError
from engine.factors import static_envelope
from engine.presets import load_bridge, load_vehicle
from engine.scenario import KMH, RoadSpec, Scenario, run_scenario
from engine.study import WorkUnit, sweep
from engine.study_spec import PAPER_SPEEDS, StudySpec, load_study, paper_study, run_study
from engine.validation import speed_range
from engine.study_store import UnitStore

FAST = {"approach": 5.0, "n_profiles": 3, "seed": 3}


@pytest.mark.parametrize("contact", ["bilateral", "unilateral"])
def test_sweep_shear_factors_are_those_of_single_runs_and_above_1_when_dynamic(contact):
    """The study path keeps the shear only at the nodes next to the supports (bilateral: the deck marched
    from the entry map; unilateral: the whole crossing, every node): the same factors as a run's
    histories; the mean, std and critical speed of a shear factor work as a moment factor's."""
    bridge, vehicle = load_bridge("simply-supported-15"), load_vehicle("5-axle")
    result = sweep(bridge, vehicle, "C", [60.0, 100.0], approach=8.0, n_profiles=2, seed=2, contact=contact)
    assert result.shear_names == ["V0R", "V1L"]
    for i, v in enumerate(result.speeds_kmh):
        for k in range(2):
            run = run_scenario(result.scenario(v), n_profiles=1, histories=True, first_profile=k)
            for name in result.shear_names:
                assert run.factors.shear[name].factor[0] == pytest.approx(result.shear[name][i, k], rel=1e-11, abs=0)
    np.testing.assert_array_equal(result.mean("V0R"), result.shear["V0R"].mean(axis=1))
    assert result.critical("V1L").mean == result.mean("V1L").max() > 1.0


def test_speed_range_includes_both_ends_and_always_the_stop():
    assert speed_range("10:20:5").tolist() == [10.0, 15.0, 20.0]
    assert speed_range("10:21:5").tolist() == [10.0, 15.0, 20.0, 21.0]
    assert speed_range("42").tolist() == [42.0]
    paper = speed_range(PAPER_SPEEDS)
    # 10 km/h, then every multiple of 1.08 km/h (0.3 m/s) from 10.8 to 119.88, then 120: 104 speeds
    assert len(paper) == 104 and paper[0] == 10.0 and paper[1] == 10.8 and paper[-2] == 119.88 and paper[-1] == 120.0
    np.testing.assert_allclose(paper[1:-1] / 1.08, np.arange(10, 112), rtol=0, atol=1e-9)
    assert speed_range("paper").tolist() == paper.tolist() == speed_range(" Paper ").tolist()


@pytest.mark.parametrize("text", ["10:5:1", "0:10:1", "10:20:0", "10:20", "a:b:c", "10:20:-1", "nan:20:1", ""])
def test_malformed_speed_ranges_are_input_errors(text):
    with pytest.raises(InputError, match="^speeds: "):
        speed_range(text)


def test_sweep_equals_the_same_runs_one_by_one():
    bridge, vehicle = load_bridge("continuous-2x15"), load_vehicle("2-axle")
    result = sweep(bridge, vehicle, "B", [70.0, 110.0], **FAST)
    assert result.values["SDAF1"].shape == (2, 3)
    for i, v in enumerate(result.speeds_kmh):
        for k in range(3):
            # exactly what `vbi run` does (full histories, one profile), for profile k of the seed
            run = run_scenario(result.scenario(v), n_profiles=1, histories=True, first_profile=k)
            for name in result.factor_names:
                assert run.factors.values[name][0] == pytest.approx(result.values[name][i, k], rel=1e-12, abs=0)
            assert result.shear_names == list(run.factors.shear) == ["V0R", "V1L", "V1R", "V2L"]
            for name in result.shear_names:       # the shear factors next to the supports, from the histories
                assert run.factors.shear[name].factor[0] == pytest.approx(result.shear[name][i, k], rel=1e-12, abs=0)
            assert run.factors.max_total_sagging_x[0] == result.max_sagging_x[i, k]
            assert run.factors.max_total_hogging_x[0] == result.max_hogging_x[i, k]
    mean = result.values["HDAF"].mean(axis=1)
    np.testing.assert_array_equal(result.mean("HDAF"), mean)
    np.testing.assert_allclose(result.std("HDAF"), result.values["HDAF"].std(axis=1, ddof=1))
    crit = result.critical("HDAF")
    assert crit.mean == mean.max() and crit.speed_kmh == result.speeds_kmh[np.argmax(mean)]


def _section_and_full_length(names):
    section = [n for n in names if n in ("DAF", "HDAF") or n.startswith("SDAF") or n.startswith("HDAF")]
    return section, [n for n in names if n not in section]


def test_crawl_moving_force_gives_section_factors_1_and_full_length_factors_their_closed_form():
    """At 1 km/h on a smooth road the crossing is quasi-static.

    Section factors (DAF, SDAF_i, HDAF) are then 1. The full-length factors (docs/model.md §5) divide the
    maximum over a region by the static maximum *at the section*, so for a crawl they are a ratio
    of static maxima, not 1. For one force P on two equal spans L (three-moment equation), the
    moment under the load at a = uL in span 1 is P·L·[u(1 − u) − u²(1 − u²)/4]; at mid-span it
    is 13/64·P·L, the span's maximum is at u ≈ 0.432 (1 − 2.5u + u³ = 0): FSDAF ≈ 1.0212. The
    largest hogging moment of a single force is at the support: FHDAF = 1. On a simply supported
    span the largest moment of a single force is under it at mid-span: FDAF = 1.
    """
    L = 15.0
    for bridge_name in ("simply-supported-15", "continuous-2x15"):
        result = sweep(bridge_name, "moving-force", "smooth", [1.0], n_profiles=1, approach=1.0)
        section, full = _section_and_full_length(result.factor_names)
        for name in section:
            assert result.mean(name)[0] == pytest.approx(1.0, abs=1e-3), name
        if bridge_name == "simply-supported-15":
            assert result.mean("FDAF")[0] == pytest.approx(1.0, abs=1e-3)
            continue
        u = np.arange(0.0, L + 1e-9, 0.5) / L                      # the nodes of span 1
        under_load = u * (1 - u) - u**2 * (1 - u**2) / 4
        closed_form = under_load.max() / (13 / 64)
        assert closed_form == pytest.approx(1.0212, abs=1e-4)
        for name in ("FSDAF1", "FSDAF2"):
            assert result.mean(name)[0] == pytest.approx(closed_form, abs=1e-3), name
        assert result.mean("FHDAF")[0] == pytest.approx(1.0, abs=1e-3)


def test_crawl_truck_full_length_factors_equal_the_ratio_of_static_maxima():
    bridge, truck = load_bridge("continuous-2x15"), load_vehicle("2-axle")
    result = sweep(bridge, truck, "smooth", [1.0], n_profiles=1, approach=1.0)
    section, full = _section_and_full_length(result.factor_names)
    for name in section:
        assert result.mean(name)[0] == pytest.approx(1.0, abs=1e-3), name
    model = build_bridge_model(bridge)
    static = static_envelope(model, truck)
    x = model.x_nodes
    for s in model.sections:
        if s.kind == "sagging":
            region = (x >= s.region[0] - 1e-9) & (x <= s.region[1] + 1e-9)
            ratio = static.moment_max[region].max() / static.moment_max[s.node]
            name = f"FSDAF{s.name[1:]}"
        else:
            ratio = static.moment_min.min() / static.moment_min[s.node]
            name = "FHDAF"
        assert result.mean(name)[0] == pytest.approx(ratio, abs=1e-3), name
    assert result.mean("FSDAF1")[0] > 1.03  # the truck's static maximum on span 1 is well off mid-span


def test_resume_store_round_trip_is_bit_identical_and_keyed_by_every_setting(tmp_path):
    args = ("simply-supported-15", "2-axle", "A", [60.0, 90.0])
    first = sweep(*args, store=tmp_path, **FAST)
    files = sorted(p.name for p in tmp_path.iterdir())
    assert len(files) == 2 and all(f.endswith(".npz") for f in files)
    calls = []
    resumed = sweep(*args, store=tmp_path, resume=True, progress=lambda unit, done, total: calls.append(done), **FAST)
    assert calls == []  # nothing recomputed
    for name in first.factor_names:
        np.testing.assert_array_equal(first.values[name], resumed.values[name])
    np.testing.assert_array_equal(first.max_sagging_x, resumed.max_sagging_x)
    # a changed setting never reuses a stale unit
    other = sweep(*args, store=tmp_path, resume=True, progress=lambda u, d, t: calls.append(d), **(FAST | {"seed": 4}))
    assert calls == [1, 2] and not np.array_equal(other.values["DAF"], first.values["DAF"])
    unit = WorkUnit(Scenario(bridge=load_bridge("simply-supported-15"), vehicle=load_vehicle("2-axle"), speed=60 * KMH,
                             road=RoadSpec(roughness="A", seed=3), approach=5.0), 3)
    assert UnitStore(tmp_path).load(unit) is not None
    settings = json.loads(str(np.load(UnitStore(tmp_path).path(unit))["__settings__"]))
    assert settings["speed"] == 60 * KMH and settings["classes"] == ["A"] and settings["n_profiles"] == 3


def test_a_unit_file_holds_its_results_as_one_array_and_a_store_of_one_member_per_result_still_resumes(tmp_path):
    """The store writes a unit's results as one (n_results, n_profiles) array with their names; a store
    written with one zip member per result (before) is read as it was: resumed, nothing recomputed."""
    args = ("simply-supported-15", "2-axle", "A", [60.0, 90.0])
    first = sweep(*args, store=tmp_path, **FAST)
    for path in sorted(tmp_path.glob("*.npz")):
        with np.load(path) as data:
            assert sorted(data.files) == ["__digest__", "__names__", "__settings__", "values"]
            names, values = list(data["__names__"]), data["values"]
            assert values.shape == (len(names), FAST["n_profiles"]) and "A/DAF" in names
            members = {str(n): values[k] for k, n in enumerate(names)}
            members.update(__settings__=data["__settings__"], __digest__=data["__digest__"])
        np.savez(path, **members)                      # the layout of one member per result
    calls = []
    resumed = sweep(*args, store=tmp_path, resume=True, progress=lambda unit, done, total: calls.append(done), **FAST)
    assert calls == []
    for name in first.factor_names:
        np.testing.assert_array_equal(first.values[name], resumed.values[name])
    with np.load(sorted(tmp_path.glob("*.npz"))[0]) as data:   # and such a file is checked as before
        members = {k: data[k] for k in data.files}
    members["A/DAF"] = members["A/DAF"] * 10.0
    np.savez(sorted(tmp_path.glob("*.npz"))[0], **members)
    store = UnitStore(tmp_path)
    again = sweep(*args, store=store, resume=True, progress=lambda unit, done, total: calls.append(done), **FAST)
    assert calls == [2] and len(store.corrupt) == 1 and store.corrupt[0] == sorted(tmp_path.glob("*.npz"))[0]
    for name in first.factor_names:
        np.testing.assert_array_equal(first.values[name], again.values[name])


def test_study_groups_units_into_sweeps_and_exports_dataframes():
    import pandas as pd
    spec = StudySpec(bridges=("simply-supported-15",), vehicles=("2-axle", "moving-force"), classes=("A", "B"),
                     speeds_kmh=(60.0, 90.0), n_profiles=2, approach=3.0)
    study = run_study(spec)
    assert list(study.sweeps) == [("simply-supported-15", v, c) for v in ("2-axle", "moving-force") for c in "AB"]
    assert study.n_simulations == 16
    # the first class is the same arithmetic as its own sweep; the second, crossed as the first's roads
    # scaled (one march for both, engine.batch.class_factors), equals its own sweep to round-off
    one = sweep("simply-supported-15", "2-axle", "B", [60.0, 90.0], n_profiles=2, approach=3.0)
    first = sweep("simply-supported-15", "2-axle", "A", [60.0, 90.0], n_profiles=2, approach=3.0)
    for name in one.factor_names:
        np.testing.assert_array_equal(study.sweeps[("simply-supported-15", "2-axle", "A")].values[name],
                                      first.values[name])
        np.testing.assert_allclose(study.sweeps[("simply-supported-15", "2-axle", "B")].values[name], one.values[name],
                                   rtol=1e-11, atol=0)
    from explorer.tables import study_dataframe, sweep_dataframe

    frame = study_dataframe(study)
    assert isinstance(frame, pd.DataFrame) and len(frame) == 16
    assert list(frame.columns[:5]) == ["bridge", "vehicle", "roughness", "speed_kmh", "profile"]
    summary = sweep_dataframe(one, summary=True)
    assert summary["DAF_mean"].tolist() == one.mean("DAF").tolist()
    assert summary["max_sagging_x_m_std"].tolist() == one.std("max_sagging_x").tolist()


def test_paper_study_is_the_published_one():
    spec = paper_study()
    assert [b.name for b in spec.bridges] == ["simply-supported-15", "continuous-2x15"]
    assert [v.name for v in spec.vehicles] == ["2-axle", "5-axle"]
    assert spec.classes == ("A", "B") and spec.n_profiles == 100 and len(spec.speeds_kmh) == 104
    assert spec.n_simulations == 83_200


def test_study_toml_is_strict(tmp_path):
    good = tmp_path / "s.toml"
    good.write_text('bridges = ["continuous-2x15"]\nvehicles = ["2-axle"]\nclasses = ["a"]\n'
                    'speeds = [40, 60.5]\nprofiles = 4\napproach = 10\n')
    spec = load_study(good)
    assert spec.classes == ("A",) and spec.speeds_kmh == (40.0, 60.5) and spec.n_profiles == 4
    assert spec.approach == 10.0 and spec.name == "s"
    cases = {
        'profils = 3': "unknown key 'profils'",
        'profiles = 0': "profiles: must be an integer >= 1",
        'profiles = 2.5': "profiles must be an integer",
        'classes = ["F"]': "roughness: unknown class 'F'",
        'speeds = "10:5:1"': "speeds: need START <= STOP",
        'bridges = ["no-such-bridge"]': "bridge",
    }
    for line, message in cases.items():
        key = line.split()[0]
        text = "\n".join(f"{k} = {v}" for k, v in {"bridges": '["continuous-2x15"]', "vehicles": '["2-axle"]',
                                                    "classes": '["A"]'}.items() if k != key) + "\n" + line + "\n"
        bad = tmp_path / "bad.toml"
        bad.write_text(text)
        with pytest.raises(InputError, match=message):
            load_study(bad)
    (tmp_path / "missing.toml").write_text('bridges = ["continuous-2x15"]\nvehicles = ["2-axle"]\n')
    with pytest.raises(InputError, match="missing key 'classes'"):
        load_study(tmp_path / "missing.toml")


@pytest.mark.parametrize("kwargs, message", [
    ({"n_profiles": 0}, "profiles: must be an integer >= 1"),
    ({"n_profiles": -2}, "profiles: must be an integer >= 1"),
    ({"speeds_kmh": [10.0, -5.0]}, "speeds: must be > 0 km/h, got -5"),
    ({"speeds_kmh": []}, "speeds: no speed"),
    ({"roughness": "Q"}, "roughness: unknown class"),
    ({"approach": -1.0}, "approach"),
    ({"workers": 0}, "workers: must be an integer >= 1"),
])
def test_bad_sweep_arguments_are_input_errors(kwargs, message, tmp_path):
    args = {"bridge": "simply-supported-15", "vehicle": "2-axle", "roughness": "A", "speeds_kmh": [60.0],
            "n_profiles": 2, "store": tmp_path / "store"} | kwargs
    with pytest.raises(InputError, match=message):
        sweep(**args)
    assert not (tmp_path / "store").exists()

