"""Numbers typed in the browser (Debian chromium via playwright, the fixtures of test_explorer_browser):
what runs is what was typed, or nothing. viser's number boxes strip what the browser cannot parse
("1e9" becomes 19, "0.5e2" becomes 0.52), so the speed, the bump height, the profile seed and the speed
sweep's fields are typed into text fields read on the server when Set (or Run sweep) is clicked; after a
refusal the field, the slider and the readout show the value in force. No slider shows its number box."""

from __future__ import annotations

import os
import shutil

import pytest

import test_explorer_browser as eb
from test_explorer_browser import expand_sweep, fill_sweep, readout, slider, typed_field, wait_for, wait_run


@pytest.fixture(scope="module")
def tab():
    """One chromium page on a live explorer server, as test_explorer_browser's fixtures make it."""
    if not (os.path.exists(eb.CHROMIUM) or shutil.which(eb.CHROMIUM)):
        eb._missing(f"no chromium at {eb.CHROMIUM} (apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        eb._missing("playwright is not installed (pip install -e '.[test]')")
    from explorer.app import ExplorerApp

    app = ExplorerApp(host="127.0.0.1", port=eb._free_port())
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=eb.CHROMIUM, args=eb.ARGS)
            context, page, session = eb.open_tab(browser, app)
            yield page, session
            context.close()
            browser.close()
    finally:
        app.stop()


def type_and_set(page, field, handle, text: str, button: str) -> None:
    """Replace the field's text by ``text`` key by key, as a user types it, and click ``button`` once
    the server holds the whole text (``handle``: the field's server-side handle)."""
    field.select_text()
    field.press_sequentially(text)
    wait_for(lambda: handle.value == text, what=f"the server to hold {text!r}")
    page.get_by_role("button", name=button, exact=True).click()


def slider_value(page, index: int) -> str:
    return slider(page, index).get_attribute("aria-valuenow")


def test_the_sliders_own_number_boxes_are_hidden(tab):
    page, session = tab
    p = session.panels
    for handle in (p.speed, p.bump, p.deck_scale, p.road_scale, p.time, p.rate):
        box = page.locator(f"[id='{handle._impl.uuid}'] + .mantine-NumberInput-root")
        assert box.count() == 1 and not box.is_visible(), handle.label
    assert typed_field(page, "Speed, typed (km/h)").input_value() == "80"
    # no number box is left in the panel at all: every other number is a text field
    expand_sweep(page)
    assert page.locator(".mantine-NumberInput-root:visible").count() == 0


def test_the_exaggeration_and_rate_sliders_still_work_and_their_values_are_shown(tab):
    page, session = tab
    p = session.panels
    page.get_by_text("Deflection ×1000 · road ×", exact=False).wait_for()
    page.get_by_text("Playback rate 1×", exact=True).wait_for()
    slider(page, 5).focus()                                   # the playback rate: 1.0 -> 1.1
    page.keyboard.press("ArrowRight")
    wait_for(lambda: session.playback.rate == pytest.approx(1.1), what="the rate at 1.1")
    page.get_by_text("Playback rate 1.1×", exact=True).wait_for()
    page.keyboard.press("ArrowLeft")
    wait_for(lambda: session.playback.rate == pytest.approx(1.0), what="the rate back at 1")
    page.get_by_text("Playback rate 1×", exact=True).wait_for()
    slider(page, 2).focus()                                   # the deflection exaggeration: 1000 -> 1001
    page.keyboard.press("ArrowRight")
    wait_for(lambda: session.view.scale.deck == 1001.0, what="the deflection exaggeration at 1001")
    page.get_by_text(f"Deflection ×1001 · road ×{session.view.scale.road:g}", exact=True).wait_for()
    page.keyboard.press("ArrowLeft")
    wait_for(lambda: session.view.scale.deck == 1000.0 and p.deck_scale.value == 1000.0,
             what="the deflection exaggeration back at 1000")


@pytest.mark.parametrize("text, message", [
    ("1e9", "speed: must be in [5, 150] km/h, got 1e9"),
    ("-5", "speed: must be in [5, 150] km/h, got -5"),
    ("abc", "speed: must be a number, got 'abc'"),
])
def test_a_refused_typed_speed_never_runs_and_every_control_shows_the_speed_in_force(tab, text, message):
    page, session = tab
    wait_for(session.settled, what="the session to settle")
    in_force = session.run_settings.speed_kmh
    generation, runs = session.simulator.generation, len(session.shown)
    field = typed_field(page, "Speed, typed (km/h)")
    before = len(session.rejected)
    type_and_set(page, field, session.panels.speed_typed, text, "Set speed")
    wait_for(lambda: len(session.rejected) > before, what=f"the refusal of {text!r}")
    assert session.rejected[-1] == message
    page.get_by_text(f"Rejected: {message}").wait_for()          # next to the control, in the Scenario folder
    shown = f"{in_force:g}"
    wait_for(lambda: field.input_value() == shown, what=f"the field back at {shown}")
    assert slider_value(page, 0) == shown and session.panels.speed.value == in_force
    wait_for(lambda: f"at {in_force:.0f} km/h" in readout(page), what="the readout of the speed in force")
    wait_for(session.settled, what="the session to settle")
    assert session.simulator.generation == generation and len(session.shown) == runs   # nothing ran
    assert session.settings.speed_kmh == session.run_settings.speed_kmh == in_force
    assert all(s.speed_kmh != 19.0 for s in session.shown)


def test_a_typed_speed_in_exponent_form_runs_at_that_speed(tab):
    page, session = tab
    field = typed_field(page, "Speed, typed (km/h)")
    type_and_set(page, field, session.panels.speed_typed, "0.5e2", "Set speed")
    run = wait_run(session, lambda s: s.speed_kmh == 50.0, "the run at 50 km/h")
    assert run.result.speed == pytest.approx(50.0 / 3.6, rel=1e-12)
    wait_for(lambda: field.input_value() == "50", what="the field to show 50")
    wait_for(lambda: slider_value(page, 0) == "50", what="the slider at 50")
    wait_for(lambda: "at 50 km/h" in readout(page), what="the readout at 50 km/h")
    wait_for(session.settled, what="the session to settle")
    assert session.run_settings.speed_kmh == 50.0 and session.shown[-1].speed_kmh == 50.0


def test_the_slider_still_sets_the_speed_and_the_typed_field_follows(tab):
    page, session = tab
    wait_for(session.settled, what="the session to settle")
    start = session.run_settings.speed_kmh
    slider(page, 0).focus()
    page.keyboard.press("ArrowRight")
    wait_run(session, lambda s: s.speed_kmh == start + 1, f"the run at {start + 1:g} km/h")
    wait_for(lambda: typed_field(page, "Speed, typed (km/h)").input_value() == f"{start + 1:g}",
             what="the typed field to follow the slider")


def test_a_typed_bump_height_is_read_in_cm_and_refused_out_of_range(tab):
    page, session = tab
    field = typed_field(page, "Bump height, typed (cm)")
    before = len(session.rejected)
    type_and_set(page, field, session.panels.bump_typed, "1e9", "Set bump height")
    wait_for(lambda: len(session.rejected) > before, what="the refusal of 1e9 cm")
    assert session.rejected[-1] == "bump height: must be in [1, 10] cm, got 1e9"
    wait_for(lambda: field.input_value() == "5", what="the field back at 5")
    type_and_set(page, field, session.panels.bump_typed, "0.7e1", "Set bump height")
    wait_run(session, lambda s: s.bump_height == pytest.approx(0.07), "the settings with a 7 cm bump")
    wait_for(lambda: field.input_value() == "7" and session.panels.bump.value == 7.0, what="field and slider at 7")


@pytest.mark.parametrize("text, message", [
    ("1e9", "profile seed: must be in [0, 99999], got 1e9"),
    ("abc", "profile seed: must be a number, got 'abc'"),
    ("1.5", "profile seed: must be a whole number, got 1.5"),
])
def test_a_refused_typed_seed_never_runs_and_the_field_shows_the_seed_in_force(tab, text, message):
    page, session = tab
    wait_for(session.settled, what="the session to settle")
    in_force = session.run_settings.seed
    generation, runs = session.simulator.generation, len(session.shown)
    field = typed_field(page, "Profile seed")
    before = len(session.rejected)
    type_and_set(page, field, session.panels.seed, text, "Set seed")
    wait_for(lambda: len(session.rejected) > before, what=f"the refusal of {text!r}")
    assert session.rejected[-1] == message
    page.get_by_text(f"Rejected: {message}").wait_for()          # in the Scenario folder
    wait_for(lambda: field.input_value() == str(in_force), what=f"the field back at {in_force}")
    wait_for(session.settled, what="the session to settle")
    assert session.simulator.generation == generation and len(session.shown) == runs   # nothing ran
    assert session.settings.seed == session.run_settings.seed == in_force
    assert f"seed {in_force}," in readout(page)


def test_a_typed_seed_in_exponent_form_runs_with_that_whole_seed(tab):
    page, session = tab
    field = typed_field(page, "Profile seed")
    wait_for(session.settled, what="the session to settle")
    runs = len(session.shown)
    type_and_set(page, field, session.panels.seed, "0.5e2", "Set seed")     # 50, not 0 (nor 0.52)
    run = wait_run(session, lambda s: s.seed == 50, "the run with seed 50")
    assert session.run_settings.profile == 0 and run is session.run
    wait_for(lambda: field.input_value() == "50", what="the field to show 50")
    wait_for(lambda: "seed 50," in readout(page), what="the readout to name seed 50")
    wait_for(session.settled, what="the session to settle")
    assert [s.seed for s in session.shown[runs:]] == [50] and session.settings.seed == 50   # never 0
    page.get_by_role("button", name="New profile").click()           # the next seed, shown as typed text
    wait_run(session, lambda s: s.seed == 51, "the run with seed 51")
    wait_for(lambda: field.input_value() == "51", what="the field to show 51")


SWEEP_IN_FORCE = (("From [km/h]", "40"), ("To [km/h]", "140"), ("Step [km/h]", "5"), ("Profiles", "5"))


@pytest.mark.parametrize("label, text, message", [
    ("To [km/h]", "1e9", "sweep to: must be in [5, 150] km/h, got 1000000000"),
    ("From [km/h]", "abc", "sweep from: must be a number, got 'abc'"),
    ("Profiles", "2.5", "profiles: must be a whole number, got 2.5"),
])
def test_a_refused_sweep_field_starts_no_sweep_and_the_fields_show_the_sweep_in_force(tab, label, text, message):
    page, session = tab
    p = session.panels
    expand_sweep(page)
    shown = tuple(typed_field(page, lab).input_value() for lab, _ in SWEEP_IN_FORCE)
    generation, sweep = session.sweeper.generation, session.sweep
    before = len(session.rejected)
    handle = {"From [km/h]": p.sweep_from, "To [km/h]": p.sweep_to, "Profiles": p.sweep_profiles}[label]
    type_and_set(page, typed_field(page, label), handle, text, "Run sweep")
    wait_for(lambda: len(session.rejected) > before, what=f"the refusal of {text!r}")
    assert session.rejected[-1] == message
    page.get_by_text(f"Rejected: {message}").wait_for()          # in the Speed sweep folder
    wait_for(lambda: tuple(typed_field(page, lab).input_value() for lab, _ in SWEEP_IN_FORCE) == shown,
             what="the sweep fields back at the sweep in force")
    assert session.sweeper.generation == generation and session.sweep is sweep      # no sweep started


def test_a_typed_sweep_in_exponent_form_runs_those_speeds(tab):
    page, session = tab
    p = session.panels
    expand_sweep(page)
    generation = session.sweeper.generation
    fill_sweep(page, session, (("From [km/h]", "0.6e2"), ("To [km/h]", "1e2"), ("Step [km/h]", "20"),
                               ("Profiles", "0.3e1")))
    page.get_by_role("button", name="Run sweep", exact=True).click()
    wait_for(lambda: session.sweeper.generation > generation and session.sweep is not None
             and list(session.sweep.speeds_kmh) == [60.0, 80.0, 100.0], what="the sweep of 60, 80, 100 km/h")
    sweep = session.sweep
    assert list(sweep.speeds_kmh) == [60.0, 80.0, 100.0] and sweep.n_profiles == 3
    assert session.panels.sweep_progress.value == 100.0
    # the fields show the numbers the sweep ran with
    wait_for(lambda: (p.sweep_from.value, p.sweep_to.value, p.sweep_step.value, p.sweep_profiles.value)
             == ("60", "100", "20", "3"), what="the fields to show the sweep's numbers")
    for label, value in (("From [km/h]", "60"), ("To [km/h]", "100"), ("Profiles", "3")):
        wait_for(lambda: typed_field(page, label).input_value() == value, what=f"{label} showing {value}")
