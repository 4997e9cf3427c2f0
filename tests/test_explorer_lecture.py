"""The shipped critical speeds of the paper's cases (assets/lecture/critical-speeds.toml) and the Lecture
presets made from them: the file says how it was produced, one case is recomputed with the engine, and
the preset list holds every case at its stored speed."""

from __future__ import annotations

import numpy as np
import pytest

from engine.study_spec import PAPER_BRIDGES, PAPER_CLASSES, PAPER_VEHICLES, StudySpec, run_study
from engine.validation import paper_speeds
from explorer import session as ss
from explorer.lecture_speeds import COMMAND, CRITICAL_SPEEDS_FILE, N_PROFILES, SEED, load, main_factor_of


def test_the_file_says_how_it_was_produced_and_holds_every_paper_case_on_the_grid():
    produced, cases = load()
    assert produced["command"] == COMMAND and COMMAND in CRITICAL_SPEEDS_FILE.read_text(encoding="utf-8")
    assert (produced["profiles"], produced["seed"], produced["speeds"]) == (N_PROFILES, SEED, "paper")
    assert len(produced["date"]) == 10
    keys = {(c.bridge, c.vehicle, c.roughness) for c in cases}
    assert keys == {(b, v, c) for b in PAPER_BRIDGES for v in PAPER_VEHICLES for c in PAPER_CLASSES}
    grid = paper_speeds()
    for c in cases:
        assert c.factor == main_factor_of(c.bridge) == ("SDAF1" if c.bridge.startswith("continuous") else "DAF")
        assert grid[c.speed_index] == c.speed_kmh       # a speed of the paper's grid, not a rounded one
        assert 1.0 < c.mean < 1.5 and c.std > 0


def test_a_stored_critical_speed_is_the_highest_mean_among_its_neighbours_on_the_grid():
    """Recompute one case exactly as the file was made (the paper study's batches: both classes per unit,
    100 profiles of seed 1) at the stored speed and the grid speeds either side of it: the stored speed has
    the highest mean there, and the stored mean and std are the engine's (to 1e-9: the last bits of a
    crossing differ between machines — OpenBLAS picks its kernels, and so the order of the envelope's
    sums, by CPU; the file was made on an Intel Xeon, and an AMD Zen 3 machine's mean differs by 9e-12)."""
    case = next(c for c in load()[1] if (c.bridge, c.vehicle, c.roughness) == ("continuous-2x15", "5-axle", "B"))
    grid = paper_speeds()
    assert 0 < case.speed_index < len(grid) - 1
    speeds = tuple(grid[case.speed_index - 1: case.speed_index + 2])
    spec = StudySpec(bridges=(case.bridge,), vehicles=(case.vehicle,), classes=PAPER_CLASSES, speeds_kmh=speeds,
                     n_profiles=N_PROFILES, seed=SEED)
    sweep = run_study(spec).sweeps[(case.bridge, case.vehicle, case.roughness)]
    means = sweep.mean(case.factor)
    assert int(np.argmax(means)) == 1, means
    assert means[1] == pytest.approx(case.mean, rel=1e-9)
    assert sweep.std(case.factor)[1] == pytest.approx(case.std, rel=1e-9)


def test_every_paper_case_is_a_lecture_preset_at_80_kmh_and_at_its_critical_speed():
    layouts = {"simply-supported-15": (15.0,), "continuous-2x15": (15.0, 15.0)}
    for c in load()[1]:
        at_critical = [p for name, p in ss.LECTURE_PRESETS.items() if "critical" in name
                       and (p["spans"], p["vehicle"], p["road"]) == (layouts[c.bridge], c.vehicle, c.roughness)]
        assert len(at_critical) == 1 and at_critical[0]["speed_kmh"] == c.speed_kmh
        assert at_critical[0]["seed"] == SEED and at_critical[0]["profile"] == 0
        name = next(n for n, p in ss.LECTURE_PRESETS.items() if p is at_critical[0])
        assert f"critical {c.speed_kmh:g} km/h" in name
        ss.validate(ss.Settings().replace(**at_critical[0]))          # within the controls' ranges
    assert sum("critical" in name for name in ss.LECTURE_PRESETS) == 8
    assert sum(name.endswith(", 80 km/h") and name.startswith("Paper") for name in ss.LECTURE_PRESETS) == 8


@pytest.mark.parametrize("path", [CRITICAL_SPEEDS_FILE])
def test_the_file_is_shipped_with_the_package(path):
    import tomllib
    from pathlib import Path

    text = (Path(__file__).resolve().parent.parent / "pyproject.toml").read_text(encoding="utf-8")
    patterns = tomllib.loads(text)["tool"]["setuptools"]["package-data"]["assets"]
    relative = path.relative_to(path.parent.parent)
    assert any(relative.match(p) for p in patterns), (relative, patterns)


def test_a_lecture_preset_restores_the_servers_tyre_contact_that_the_tab_had_changed():
    """A tab switched to unilateral tyres, then a paper case chosen: the case runs with the server's contact
    model (bilateral, the paper's), as the README says — not the tab's — and the control shows it."""
    from waiting import wait_until

    from explorer import controls
    from explorer_clients import one_client

    name = next(n for n in ss.LECTURE_PRESETS if n.startswith("Paper: simply supported 15 m, 2-axle, class B"))
    with one_client() as (app, session, stop, client):
        session.request(contact="unilateral")
        wait_until(lambda: session.run_settings is not None and session.run_settings.contact == "unilateral",
                   what="the unilateral run on screen")
        controls.choose_preset(session, name)
        wait_until(lambda: session.run_settings is not None and session.run_settings.speed_kmh == 80.0
                   and session.run_settings.spans == (15.0,), what="the preset's run on screen")
        assert session.settings.contact == session.run_settings.contact == app.settings.contact == "bilateral"
        assert session.panels.contact.value == "bilateral"
