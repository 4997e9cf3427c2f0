"""Numbers typed in the browser (Debian chromium via playwright, the fixtures of test_explorer_browser):
what runs is what was typed, or nothing. viser's number boxes strip what the browser cannot parse
("1e9" becomes 19, "0.5e2" becomes 0.52), so the speed and bump height are typed into text fields read
on the server when Set is clicked; after a refusal the field, the slider and the readout show the value in force."""

from __future__ import annotations

import os
import shutil

import pytest

import test_explorer_browser as eb
from test_explorer_browser import readout, slider, wait_for, wait_run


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


def typed_field(page, label: str):
    """The text input under ``label`` (viser's text inputs have no ``for=``: the first input after it)."""
    return page.locator(f"xpath=//label[normalize-space()='{label}']/following::input[1]")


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
    for handle in (session.panels.speed, session.panels.bump):
        box = page.locator(f"[id='{handle._impl.uuid}'] + .mantine-NumberInput-root")
        assert box.count() == 1 and not box.is_visible()
    assert typed_field(page, "Speed, typed (km/h)").input_value() == "80"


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
