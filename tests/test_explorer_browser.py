"""The explorer in a real browser: Debian chromium driven by playwright against a live server.

One browser and one server for the whole module (start-up costs seconds on two cores).

Software WebGL (SwiftShader, all a headless machine without a GPU has) takes about a second of CPU to
draw one frame of the scene at its full size, and the page draws whenever the server streams a new one
(40 times a second): the browser alone would take both cores and every test would wait on it. So every
tab is opened at half the device pixel ratio (viser's own ``fixedDpr`` page option: a quarter of the
pixels) and its animation frames are limited to :data:`FRAME_RATE` a second (:data:`FRAME_LIMIT`, run
before the page's scripts), as on a slow machine. The page, its scene and its controls are the same;
the tests read what they check from the page's elements, the server's state and screenshots, none of
which needs more frames. Measured on a 2-core VM: the browser tests took 257 s instead of 505–540 s.

Without chromium or playwright these tests are skipped with the reason — except in CI
(``CI=true``), where a missing browser is a failure.
"""

from __future__ import annotations

import asyncio
import io
import os
import shutil
import socket
import threading

import numpy as np
import pytest

from engine.scenario import KMH, run_scenario
from explorer import scene as geo
from rerun_tool import rerun_cli
from waiting import wait_until

CHROMIUM = os.environ.get("VBI_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
        "--disable-quic"]
TIMEOUT = 60.0
PAGE_QUERY = "?fixedDpr=0.5"      # viser's page option: the scene drawn at half the device pixel ratio
FRAME_RATE = 4                    # animation frames a second a tab may draw
FRAME_LIMIT = """(() => {
  // Each requestAnimationFrame callback runs at the first frame of a later 1/FRAME_RATE s slot than the
  // one it was requested in: the page draws at most FRAME_RATE frames a second, every callback still runs.
  const slot = t => Math.floor(t * %d / 1000), raf = window.requestAnimationFrame.bind(window),
        caf = window.cancelAnimationFrame.bind(window), pending = new Map();
  let nextId = 1;
  window.requestAnimationFrame = callback => {
    const id = nextId++, requested = slot(performance.now());
    const tick = t => { if (slot(t) > requested) { pending.delete(id); callback(t); } else pending.set(id, raf(tick)); };
    pending.set(id, raf(tick));
    return id;
  };
  window.cancelAnimationFrame = id => { if (pending.has(id)) { caf(pending.get(id)); pending.delete(id); } };
})();""" % FRAME_RATE


def _missing(reason: str):
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"CI needs the browser tests: {reason}")
    pytest.skip(reason)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(condition, timeout: float = TIMEOUT, what: str = "condition"):
    return wait_until(condition, timeout=timeout, what=what)


def look_away(camera, position, look_at) -> None:
    """Move a client's ``camera`` from the server, as if the user had looked elsewhere, and wait until the browser
    reports it moved: a camera message it sent before applying the move would put the server's copy back where it
    was, and a Home view clicked then would find nothing to change and send nothing (viser sends a camera
    position only when it differs from the server's copy)."""
    shown = threading.Event()
    camera.on_update(lambda reported: np.allclose(reported.position, position, atol=1e-3) and shown.set())
    camera.position, camera.look_at = position, look_at
    wait_for(shown.is_set, what="the browser showing the camera moved away")


def scroll_into_view(locator, what: str) -> None:
    """Scroll ``locator``'s element into view — again if the page replaced the element meanwhile (viser redraws
    a plot's element when the server changes its options): synchronised on the element being attached and
    scrolled into view, whatever the machine's speed."""
    from playwright.sync_api import Error

    def scrolled() -> bool:
        try:
            locator.scroll_into_view_if_needed(timeout=5_000)
        except Error:                   # detached while scrolling: the locator finds the new element next time
            return False
        return True

    wait_for(scrolled, what=f"{what} scrolled into view")


def element_screenshot(locator) -> bytes | None:
    """A PNG of ``locator``'s element, or None if the page replaced the element while it was being taken (viser
    redraws a plot's element when the server changes its options): a condition that compares screenshots then
    waits for the next one."""
    from playwright.sync_api import Error

    try:
        return locator.screenshot(timeout=5_000)
    except Error:                       # detached meanwhile: the locator finds the new element next time
        return None


def wait_stream_passes(session, n: int = 10) -> None:
    """Wait until the session's streaming loop has run ``n`` more times (time passes for the scene)."""
    start = session.stream_passes
    wait_for(lambda: session.stream_passes >= start + n, what=f"{n} passes of the streaming loop")


@pytest.fixture(scope="module")
def browser():
    if not (os.path.exists(CHROMIUM) or shutil.which(CHROMIUM)):
        _missing(f"no chromium at {CHROMIUM} (apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("playwright is not installed (pip install -e '.[test]')")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    from explorer.app import ExplorerApp

    explorer = ExplorerApp(host="127.0.0.1", port=_free_port(), output_dir=tmp_path_factory.mktemp("recordings"))
    yield explorer
    explorer.stop()


def new_page(browser, url: str, viewport=None):
    """A new browser context (1100 × 680 unless ``viewport`` says otherwise) with one page on ``url``, the
    page's frames limited as the module docstring says; returns (context, page)."""
    context = browser.new_context(viewport=viewport or {"width": 1100, "height": 680})
    context.add_init_script(FRAME_LIMIT)
    page = context.new_page()
    page.set_default_timeout(TIMEOUT * 1000)
    page.goto(url + PAGE_QUERY, wait_until="domcontentloaded")
    return context, page


def open_tab(browser, app, viewport=None):
    """A new browser context on the explorer (1100 × 680 unless ``viewport`` says otherwise); returns
    (context, page, its server-side session)."""
    before = set(app.sessions)
    context, page = new_page(browser, app.url, viewport)
    (client_id,) = wait_for(lambda: tuple(set(app.sessions) - before)[:1], what="the client to connect")
    session = app.sessions[client_id]
    page.wait_for_selector("canvas", state="attached")
    page.get_by_text("Speed [km/h]").wait_for()
    wait_for(lambda: session.run is not None and session.frames.count > 5, what="the first run to play")
    return context, page, session


@pytest.fixture(scope="module")
def tab(browser, app):
    context, page, session = open_tab(browser, app)
    yield page, session
    context.close()


def wait_run(session, predicate, what):
    """Wait until the run shown satisfies ``predicate(settings)``; returns the run."""
    wait_for(lambda: session.run_settings is not None and predicate(session.run_settings), what=what)
    return session.run


def readout(page) -> str:
    """The page's text (the readouts are markdown paragraphs in the panel)."""
    return page.inner_text("body")


def choose(page, label: str, option: str) -> None:
    page.get_by_label(label).click()
    page.get_by_role("option", name=option, exact=True).click()


def slider(page, index: int):
    return page.get_by_role("slider").nth(index)


def typed_field(page, label: str):
    """The text input under ``label`` (viser's text inputs have no ``for=``: the first input after it)."""
    return page.locator(f"xpath=//label[normalize-space()='{label}']/following::input[1]")


def fill_sweep(page, session, values=(("From [km/h]", "60"), ("To [km/h]", "100"), ("Step [km/h]", "20"),
                                      ("Profiles", "3"))) -> None:
    """Type ``values`` into the Speed sweep's text fields, each once the server holds the one before (viser's
    client sends one GUI update per 50 ms: of two fields changed within that, only the later one arrives)."""
    p = session.panels
    handles = {"From [km/h]": p.sweep_from, "To [km/h]": p.sweep_to, "Step [km/h]": p.sweep_step,
               "Profiles": p.sweep_profiles}
    for label, value in values:
        typed_field(page, label).fill(value)
        wait_for(lambda h=handles[label], v=value: h.value == v, what=f"the server to hold {label} = {value}")


def expand_sweep(page) -> None:
    """Open the (collapsed) speed-sweep folder."""
    if not page.get_by_role("button", name="Run sweep").is_visible():
        page.get_by_text("Speed sweep").click()
    page.get_by_role("button", name="Run sweep").wait_for()


def project(camera, point) -> tuple[float, float]:
    """Pixel (x, y) of a world point in the client's canvas (pinhole camera of the viewer)."""
    position, target = np.asarray(camera.position), np.asarray(camera.look_at)
    up = np.asarray(camera.up_direction)
    forward = (target - position) / np.linalg.norm(target - position)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    rel = np.asarray(point, dtype=float) - position
    depth = rel @ forward
    f = 1.0 / np.tan(camera.fov / 2)
    x_ndc = f * (rel @ right) / depth / camera.aspect
    y_ndc = f * (rel @ true_up) / depth
    return (x_ndc + 1) / 2 * camera.image_width, (1 - y_ndc) / 2 * camera.image_height


# the 3D scene's canvas in the page (CSS pixels): the largest canvas that is not a plot's
SCENE_CANVAS = """() => { const c = [...document.querySelectorAll('canvas')].filter(c => !c.closest('.uplot'))
  .sort((a, b) => b.width * b.height - a.width * a.height)[0]; const r = c.getBoundingClientRect();
  return {x: r.left, y: r.top, width: r.width, height: r.height}; }"""


def screenshot_pixels(page) -> np.ndarray:
    """The pixels of the scene's canvas (the page's screenshot clipped to it: the docked panels beside it left
    out), whose columns and rows are the camera's image scaled by ``shape[1] / camera.image_width``."""
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot(clip=page.evaluate(SCENE_CANVAS)))).convert("RGB")).astype(int)


CONTROLS = ["Speed [km/h]", "Roughness", "Bump height [cm]", "Span layout", "Custom spans [m]", "Vehicle", "Tyre contact",
            "Profile seed", "Set seed", "New profile", "Deflection exaggeration ×", "Road exaggeration ×", "Follow truck",
            "Home view", "Pause", "Restart", "Time [s]", "Playback rate ×", "Run sweep", "Load critical-speed run"]


def test_page_loads_renders_the_deck_and_shows_every_control(tab):
    page, session = tab
    expand_sweep(page)
    text = page.inner_text("body")
    for label in CONTROLS + ["C1 (sagging", "B1 (hogging", "C2 (sagging", "Contact force per axle",
                             "Factors:", "SDAF1", "HDAF", "Max sagging", "Max hogging", "Min contact force"]:
        assert label in text, label
    # the deck is where the camera says it is: its pixels are concrete grey, not sky or grass
    camera = session.client.camera
    length = session.run.model.length

    def deck_is_grey():
        pixels = screenshot_pixels(page)
        scale_x = pixels.shape[1] / camera.image_width
        greys = 0
        for fraction in (0.35, 0.6, 0.85):   # between the section markers
            u, v = project(camera, (fraction * length, -4.6, -0.9))   # the deck's front face
            patch = pixels[int(v * scale_x) - 2:int(v * scale_x) + 3, int(u * scale_x) - 2:int(u * scale_x) + 3]
            r, g, b = patch.reshape(-1, 3).mean(axis=0)
            greys += abs(r - g) < 20 and abs(g - b) < 20 and 60 < g < 240
        return [pixels] if greys >= 2 else None

    (pixels,) = wait_for(deck_is_grey, what="the deck's grey where the camera puts the deck")
    width = pixels.shape[1]
    background = pixels[5:40, int(0.3 * width):int(0.6 * width)].reshape(-1, 3).mean(axis=0)
    assert np.abs(pixels.reshape(-1, 3) - background).sum(axis=1).max() > 100   # not a blank canvas


def test_tabs_draw_the_scene_at_half_resolution_and_at_most_frame_rate_frames_a_second(tab):
    """The test tabs' settings (module docstring) are in force: the scene's WebGL canvas (the one viser
    exposes to tests) holds half as many pixels across as it is wide on the page, and three chained
    animation frames fall in three successive 1/FRAME_RATE s slots or later (each callback in a later
    slot than the one it was requested in)."""
    page, _ = tab
    sizes = page.evaluate("() => { const c = window.__viserMutable.canvas; return [c.width, c.clientWidth]; }")
    assert abs(sizes[0] - 0.5 * sizes[1]) <= 1, sizes
    stamps = page.evaluate("""() => new Promise(done => { const t = [performance.now()];
      const next = s => { t.push(s); if (t.length < 4) requestAnimationFrame(next); else done(t); };
      requestAnimationFrame(next); })""")
    slots = [int(t * FRAME_RATE // 1000) for t in stamps]
    assert all(b > a for a, b in zip(slots, slots[1:])), (stamps, slots)


def test_a_paused_picture_settles_and_playback_resumes(tab, tmp_path):
    """Pause with the truck over the pier and take a picture once it has stopped changing (as
    docs/explorer_screenshots.py does for the README's pictures); play and restart resume the loop."""
    page, session = tab
    target = tmp_path / "explorer.png"
    res = session.run.result
    k = int(np.argmin(np.abs(res.axle_positions[:, 0] - 0.62 * session.run.model.length)))
    page.get_by_role("button", name="Pause").click()
    wait_for(lambda: not session.playback.playing, what="pause")
    session.playback.seek(float(res.time[k]))
    close = page.locator(".mantine-Notification-closeButton")   # viser's "software WebGL" notice
    if close.count():
        close.first.click()
    wait_for(lambda: session.view.step == k, what="the scene at the paused step")
    settled = [None]

    def picture_settled():        # two screenshots in a row are the same: the paused frame is drawn
        previous, settled[0] = settled[0], page.screenshot()
        return previous is not None and previous == settled[0]

    wait_for(picture_settled, what="the paused picture to stop changing")
    target.parent.mkdir(exist_ok=True)
    tmp = target.with_suffix(".tmp.png")
    page.screenshot(path=str(tmp))
    tmp.replace(target)
    assert screenshot_pixels(page).std() > 10        # a real picture, not a blank page
    frozen = session.playback.t
    wait_stream_passes(session)
    assert session.playback.t == frozen
    page.get_by_role("button", name="Play").click()
    wait_for(lambda: session.playback.playing, what="play")
    page.get_by_role("button", name="Restart").click()
    wait_for(lambda: session.playback.t < session.playback.start + 1.0, what="restart")
    assert session.playback.playing
    # the following tests drive controls: pause this tab so that the (software-rendered) browser
    # is not busy drawing 40 frames a second; a new run is still drawn when it is swapped in
    page.get_by_role("button", name="Pause").click()
    wait_for(lambda: not session.playback.playing, what="pause")


def test_speed_slider_resimulates_at_the_new_speed(tab):
    page, session = tab
    before_text = readout(page)
    before = session.run
    assert session.run_settings.speed_kmh == 80.0
    slider(page, 0).focus()
    for _ in range(7):               # a quick drag: only the last value must end up shown
        page.keyboard.press("ArrowRight")
    run = wait_run(session, lambda s: s.speed_kmh == 87.0, "the run at 87 km/h")
    assert run is not before
    assert run.scenario.speed == pytest.approx(87.0 * KMH) and run.result.speed == pytest.approx(87.0 * KMH)
    assert session.shown[-1].speed_kmh == 87.0
    reference = run_scenario(run.scenario)
    np.testing.assert_array_equal(run.result.moments, reference.result.moments)
    wait_for(lambda: "at 87 km/h" in readout(page), what="the readout of the new run")
    assert readout(page) != before_text
    wait_for(session.settled, what="the session to settle")
    assert session.run_settings.speed_kmh == 87.0       # nothing stale arrived later


def test_roughness_change_regenerates_the_road(tab):
    page, session = tab
    old = session.run
    choose(page, "Roughness", "D")
    run = wait_run(session, lambda s: s.road == "D", "the class D run")
    assert run.road.label.startswith("ISO 8608 class D") and not np.allclose(run.road.heights, old.road.heights)
    assert np.std(run.road.heights) > 3 * np.std(old.road.heights)
    strip = session.view.roads["approach"].vertices.reshape(-1, 2, 3)
    wait_for(lambda: session.view.run is run, what="the scene to show the new run")
    strip = session.view.roads["approach"].vertices.reshape(-1, 2, 3)
    expected = session.view.scale.road * np.interp(strip[:, 0, 0], run.road.x, run.road.heights[0])
    np.testing.assert_allclose(strip[:, 0, 2], expected, atol=1e-5)


def test_three_spans_rebuild_the_beam_with_four_supports(tab):
    page, session = tab
    choose(page, "Span layout", "3×15 m")
    run = wait_run(session, lambda s: s.spans == (15.0, 15.0, 15.0), "the 3x15 run")
    wait_for(lambda: session.view.run is run, what="the scene to show the new run")
    assert len(session.view.piers) == 4
    np.testing.assert_allclose([p.position[0] for p in session.view.piers], [0.0, 15.0, 30.0, 45.0])
    assert sorted(m.text for m in session.view.markers) == ["B1", "B2", "C1", "C2", "C3"]
    assert session.view.deck.vertices.shape == (4 * run.model.n_nodes, 3)
    page.get_by_text("C3 (sagging").wait_for()
    page.get_by_text("B2 (hogging").wait_for()
    wait_for(lambda: "HDAF2" in readout(page), what="the 3-span factors")


def test_invalid_values_reaching_the_server_are_rejected(tab, app):
    page, session = tab
    from viser import _messages

    generation, runs = session.simulator.generation, len(session.shown)
    speed = session.panels.speed
    message = _messages.GuiUpdateMessage(speed._impl.uuid, {"value": 1000.0})   # what a forged client sends
    gui = session.client.gui
    asyncio.run_coroutine_threadsafe(gui._handle_gui_updates(session.client.client_id, message),
                                     gui._event_loop).result(10)
    wait_for(lambda: session.rejected, what="the rejection")
    assert session.rejected[-1].startswith("speed: must be in [5, 150] km/h")
    page.get_by_text("Rejected").first.wait_for()
    # a malformed custom layout typed into the page is rejected too
    # viser's text-input label has no for=: find the field by its initial value, then keep its id
    field_id = page.locator("input.mantine-TextInput-input[value='15, 20']").get_attribute("id")
    field = page.locator(f"[id='{field_id}']")
    field.fill("15, abc")
    field.press("Enter")
    choose(page, "Span layout", "custom")
    wait_for(lambda: any(m.startswith("spans: ") for m in session.rejected), what="the spans rejection")
    wait_for(session.settled, what="the session to settle")
    assert session.simulator.generation == generation and len(session.shown) == runs
    assert session.run_settings.speed_kmh == 87.0 and session.run_settings.spans == (15.0, 15.0, 15.0)


def test_values_of_the_wrong_type_are_rejected_in_the_panel_without_a_server_error(tab, app):
    """What a modified client could send, through the connection's own message dispatch: the handler
    returns normally (no exception in viser's loop), the panel says why, nothing is simulated and
    a huge text is not echoed whole."""
    page, session = tab
    from viser import _messages

    wait_for(session.settled, what="the session to settle")
    generation, runs = session.simulator.generation, len(session.shown)
    gui = session.client.gui
    p = session.panels

    def send(handle, value):
        message = _messages.GuiUpdateMessage(handle._impl.uuid, {"value": value})
        dispatch = gui._websock_interface._handle_incoming_message(session.client.client_id, message)
        asyncio.run_coroutine_threadsafe(dispatch, gui._event_loop).result(10)   # raises if the server failed

    for handle, value, expected in ((p.speed, "abc", "Speed [km/h]: expected a number, got 'abc'"),
                                    (p.speed, None, "Speed [km/h]: expected a number, got None"),
                                    (p.speed, [1, 2], "Speed [km/h]: expected a number, got [1, 2]"),
                                    (p.speed, "100", "Speed [km/h]: expected a number, got '100'"),
                                    (p.deck_scale, float("nan"), "Deflection exaggeration ×: expected a whole number"),
                                    (p.seed, 1.5, "Profile seed: expected text, got 1.5")):
        before = len(session.rejected)
        send(handle, value)
        wait_for(lambda: len(session.rejected) > before, what=f"the rejection of {value!r}")
        assert session.rejected[-1].startswith(expected.split(": ", 1)[0]) and expected.split(": ", 1)[1][:20] in \
            session.rejected[-1], session.rejected[-1]
    huge = "15, " * 250_000
    before = len(session.rejected)
    send(p.spans, huge)
    choose(page, "Span layout", "custom")
    wait_for(lambda: len(session.rejected) > before, what="the rejection of the huge spans text")
    assert session.rejected[-1].startswith("spans: ") and len(session.rejected[-1]) <= 160
    page.get_by_text("Rejected").first.wait_for()
    wait_for(session.settled, what="the session to settle")
    assert session.simulator.generation == generation and len(session.shown) == runs
    assert p.layout.value != "custom"                  # the rejected layout was set back to the one in force
    send(p.spans, "15, 20")                            # leave the text as the next tests expect it


def test_two_browser_contexts_keep_independent_scenarios(browser, app, tab):
    page, session = tab
    context, page2, session2 = open_tab(browser, app)
    try:
        assert session2 is not session
        assert session2.run_settings.speed_kmh == 80.0 and session2.run_settings.spans == (15.0, 15.0)
        slider(page2, 0).focus()
        page2.keyboard.press("ArrowLeft")
        page2.keyboard.press("ArrowLeft")
        wait_run(session2, lambda s: s.speed_kmh == 78.0, "the second tab's run at 78 km/h")
        assert session.run_settings.speed_kmh == 87.0 and session.run_settings.spans == (15.0, 15.0, 15.0)
        assert len(session2.view.piers) == 3 and len(session.view.piers) == 4
        wait_for(lambda: "at 78 km/h" in readout(page2), what="the second tab's readout")
        assert "at 87 km/h" in readout(page) and "at 78 km/h" not in readout(page)
    finally:
        context.close()
    wait_for(lambda: session2.client.client_id not in app.sessions, what="the closed tab's session to end")


def test_loss_of_contact_is_highlighted(tab):
    page, session = tab
    choose(page, "Span layout", "2×15 m")
    choose(page, "Roughness", "E")
    slider(page, 0).focus()
    page.keyboard.press("End")                      # 150 km/h on a class E road: the wheels leave the road
    run = wait_run(session, lambda s: s.road == "E" and s.speed_kmh == 150.0 and s.spans == (15.0, 15.0),
                   "the class E run at 150 km/h")
    forces = run.result.contact_forces[0]
    assert forces.min() <= 0
    page.get_by_text("total tyre force ≤ 0, wheel shown red").wait_for()      # the readout says LOSS OF CONTACT
    # the contact plot: a zero line and a shaded band exactly where a wheel has lost contact
    wait_for(lambda: session.panels._run is run, what="the plots of the class E run")
    time_s, *series, zero, band, _ = session.panels.contact_plot.data
    shown = np.searchsorted(run.result.time, time_s)
    assert np.all(zero == 0.0) and len(series) == run.scenario.vehicle.n_axles
    np.testing.assert_array_equal(band, (forces[shown] <= 0).any(axis=1).astype(float))
    assert band.sum() > 0
    if session.playback.playing:
        page.get_by_role("button", name="Pause").click()
    wait_for(lambda: not session.playback.playing, what="pause")
    k, axle = np.unravel_index(np.argmin(forces), forces.shape)
    session.playback.seek(float(run.result.time[k]))
    wait_for(lambda: session.view.run is run and session.view.step == k, what="the step of the minimum force")
    assert session.view.lost[axle]
    from explorer.scene_view import LOST_COLOUR, WHEEL_COLOUR

    left, right = session.view.wheels[axle]
    assert tuple(left.color) == LOST_COLOUR and tuple(right.color) == LOST_COLOUR
    lost_now = forces[k] <= 0
    for i, (l, r) in enumerate(session.view.wheels):
        assert tuple(l.color) == (LOST_COLOUR if lost_now[i] else WHEEL_COLOUR)
    page.get_by_label("Follow truck").check()        # the camera comes to the truck: the red wheel is in view
    camera = session.client.camera
    from explorer.streaming import FOLLOW_AHEAD_M

    wait_for(lambda: abs(camera.look_at[0] - FOLLOW_AHEAD_M - session.last_pose.wheel_centre[:, 0].mean()) < 1e-6,
             what="the camera to follow the truck")
    centre = session.last_pose.wheel_centre[axle]

    def wheel_is_red():
        pixels = screenshot_pixels(page)
        scale_px = pixels.shape[1] / camera.image_width
        u, v = project(camera, (centre[0], -geo.TRACK / 2 - geo.WHEEL_WIDTH / 2, centre[2]))
        u, v = int(u * scale_px), int(v * scale_px)
        patch = pixels[v - 8:v + 9, u - 8:u + 9]
        red = (patch[..., 0] > 150) & (patch[..., 1] < 90) & (patch[..., 2] < 90)
        return red.sum() > 20

    wait_for(wheel_is_red, what="the lifted wheel to be drawn red where the camera puts it")
    page.get_by_label("Follow truck").uncheck()
    # unilateral tyres chosen in the page: the wheels leave the road, no tyre pulls, the band marks the flights
    choose(page, "Tyre contact", "unilateral")
    run = wait_run(session, lambda s: s.contact == "unilateral" and s.road == "E", "the unilateral run")
    assert run.result.contact_model == "unilateral" and run.scenario.contact == "unilateral"
    off = ~run.result.in_contact[0]
    assert off.any() and run.result.contact_forces[0].min() >= 0.0
    wait_for(lambda: session.panels._run is run, what="the plots of the unilateral run")
    time_s, *_, band, _ = session.panels.contact_plot.data
    np.testing.assert_array_equal(band, off[np.searchsorted(run.result.time, time_s)].any(axis=1).astype(float))
    # the Loss of contact list: every flight of every axle (the engine's lift-off intervals), in time order;
    # choosing one in the page goes there, paused, with that wheel drawn lifted
    from engine.simulation import lift_off_intervals
    from explorer.panels import EVENTS_PROMPT, MAX_EVENTS, event_label

    flights = sorted(({"axle": i + 1, **e} for i, axle in enumerate(lift_off_intervals(run.result)) for e in axle),
                     key=lambda e: (e["t_start"], e["axle"]))
    assert tuple(session.panels.events.options) == (EVENTS_PROMPT, *(event_label(e) for e in flights[:MAX_EVENTS]))
    # the first flight too (the list shows its prompt, not a flight, so every entry is a choice), and again
    first = flights[0]
    for _ in range(2):
        choose(page, "Loss of contact", event_label(first))
        wait_for(lambda: not session.playback.playing and session.playback.t == first["t_start"]
                 and session.panels.events.value == EVENTS_PROMPT, what="the playback at the first lift-off")
        page.get_by_role("button", name="Restart").click()       # elsewhere, so that the second choice moves it
        wait_for(lambda: session.playback.t != first["t_start"], what="the playback away from the lift-off")
    chosen = flights[min(2, len(flights) - 1)]
    choose(page, "Loss of contact", event_label(chosen))
    wait_for(lambda: not session.playback.playing and session.playback.t == chosen["t_start"],
             what="the playback at the chosen lift-off")
    k = int(np.argmin(np.abs(run.result.time - chosen["t_start"])))
    wait_for(lambda: session.view.step == k, what="the scene at the lift-off")
    assert session.view.lost[chosen["axle"] - 1]
    choose(page, "Tyre contact", "bilateral")
    wait_run(session, lambda s: s.contact == "bilateral", "the bilateral run again")


def test_speed_sweep_and_load_the_critical_run(tab):
    page, session = tab
    choose(page, "Roughness", "B")
    wait_run(session, lambda s: s.road == "B", "the class B run")
    expand_sweep(page)
    fill_sweep(page, session)     # every field on the server before the click (they arrive one by one)
    page.get_by_role("button", name="Run sweep").click()
    wait_for(lambda: session.sweep is not None, what="the sweep")
    sweep = session.sweep
    np.testing.assert_allclose(sweep.speeds_kmh, [60.0, 80.0, 100.0])
    assert sweep.n_profiles == 3 and session.panels.sweep_progress.value == 100.0
    page.get_by_text("Critical", exact=True).wait_for()
    page.get_by_text("Mean factor vs speed").wait_for()
    name, crit = session.critical()
    assert crit.mean == max(sweep.mean(n).max() for n in sweep.factor_names)
    page.get_by_role("button", name="Load critical-speed run").click()
    run = wait_run(session, lambda s: s.speed_kmh == crit.speed_kmh and s.profile == crit.worst_profile,
                   "the critical-speed run")
    assert run.factors.values[name][0] == pytest.approx(sweep.values[name][crit.index, crit.worst_profile],
                                                        rel=1e-9)
    assert session.panels.speed.value == crit.speed_kmh          # the controls show the loaded run
    wait_for(lambda: f"at {crit.speed_kmh:.0f} km/h" in readout(page), what="the critical run's readout")
    shown = f"seed {session.settings.seed}, profile {crit.worst_profile}"          # which profile it is
    wait_for(lambda: shown in readout(page), what=f"the readout to name {shown!r}")


def test_save_rerun_recording_button(tab, app):
    from rerun.chunk import RrdReader

    page, session = tab
    run = session.run
    if not page.get_by_role("button", name="Save rerun recording").is_visible():
        page.get_by_text("Recording", exact=True).click()
    page.get_by_role("button", name="Save rerun recording").click()
    (path,) = wait_for(lambda: list(session.saved), what="the recording to be saved")
    assert path.parent == app.output_dir and path.suffix == ".rrd"
    assert sorted(p.name for p in app.output_dir.iterdir()) == [path.name]      # no temporary file left
    page.get_by_text(f"Saved {path.name}").wait_for()                           # the name is shown
    # the file holds the run that was on screen
    values = {}
    for chunk in RrdReader(path).stream():
        if chunk.entity_path == "/factors":
            batch = chunk.to_record_batch()
            values.update({n: batch.column(n).to_pylist()[0][0] for n in run.factors.values
                           if n in batch.schema.names})
    assert values == {n: pytest.approx(float(v[0]), rel=1e-12) for n, v in run.factors.values.items()}


def test_every_layout_is_framed_whole_and_home_view_brings_it_back(tab):
    """After every layout change both ends of the deck are in view, its middle in the left part of
    the canvas (the panel covers the right) and the deck at least a fifth of the canvas wide; after the
    user has looked elsewhere, the Home view button (clicked in the page) frames the bridge again."""
    page, session = tab
    camera = session.client.camera

    def framed(run) -> bool:
        position, target = np.asarray(camera.position), np.asarray(camera.look_at)
        points = [(x, 0.0, 0.0) for x in (0.0, run.model.length / 2, run.model.length)]
        if any((np.asarray(point) - position) @ (target - position) <= 0 for point in points):
            return False                                           # behind the camera
        (x0, y0), (xm, _), (x1, y1) = (project(camera, point) for point in points)
        width, height = camera.image_width, camera.image_height
        inside = all(0 <= x <= width and 0 <= y <= height for x, y in ((x0, y0), (x1, y1)))
        return inside and xm <= 0.6 * width and abs(x1 - x0) >= 0.2 * width

    for layout, spans in (("simply supported 15 m", (15.0,)), ("3×15 m", (15.0, 15.0, 15.0))):
        choose(page, "Span layout", layout)
        run = wait_run(session, lambda s, spans=spans: s.spans == spans, f"the {layout} run")
        wait_for(lambda run=run: framed(run), what=f"the {layout} bridge framed whole")
    session.request(spans=(60.0, 60.0, 60.0))        # a long custom layout (as typed in Custom spans)
    run = wait_run(session, lambda s: s.spans == (60.0, 60.0, 60.0), "the 3x60 m run")
    wait_for(lambda: framed(run), what="the 180 m bridge framed whole")
    look_away(camera, (200.0, 300.0, 50.0), (200.0, 400.0, 0.0))          # the user has looked elsewhere
    assert not framed(run)
    page.get_by_role("button", name="Home view").click()
    wait_for(lambda: framed(run), what="the home view to frame the bridge")


def test_plots_show_the_current_time_as_a_vertical_cursor_with_room_for_signed_labels(tab):
    """The red "now" marker of a history plot is a vertical cursor only (no red line along the bottom,
    as a 0/1 series on a 0–1 scale drew), and the moment axis is wide enough for a signed label such
    as "-10,000" in the browser's own font (a narrower axis cut the minus sign off)."""
    from explorer.panels import _AXES

    page, session = tab
    if session.playback.playing:
        page.get_by_role("button", name="Pause").click()
        wait_for(lambda: not session.playback.playing, what="pause")
    res = session.run.result
    t = float(np.interp(0.5 * session.run.model.length, res.front_position, res.time))   # front axle mid-bridge
    session.playback.seek(t)
    handle = next(iter(session.panels.moment_plots.values()))
    wait_for(lambda: handle.data[-1].max() == 1.0 and abs(handle.data[0][int(np.argmax(handle.data[-1]))] - t) < 0.05,
             what="the marker at the time shown")
    # the first history plot (the Speed curve above it has its own red mark, a circle)
    canvas = page.locator(".uplot", has_text="moment [kN·m]").first.locator("canvas")
    scroll_into_view(canvas, "the first moment plot")
    shots = [None]

    def settled():
        previous, shots[0] = shots[0], element_screenshot(canvas)
        return previous is not None and previous == shots[0]

    wait_for(settled, what="the plot to be drawn")
    from PIL import Image

    pixels = np.asarray(Image.open(io.BytesIO(shots[0])).convert("RGB")).astype(int)
    pixels = pixels[: int(0.85 * pixels.shape[0])]          # the plot, above the legend (whose "now" key is red)
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    # #e03131 and its anti-aliased blends with the white background; not the "total" line #d9480f
    # (g - b = 57) nor the darker pixels where it crosses the blue "static" line
    now = (r > 200) & (r - g > 60) & (np.abs(g - b) < 20)
    ys, xs = np.nonzero(now)
    assert xs.size > 0, "no marker drawn"
    # the marker: the columns that are red over much of the plot's height lie within a few pixels,
    # and no row is red over more than a few columns (the old 0/1 series drew a line along the
    # bottom); a stray blend pixel of another curve does not count as either
    tall = np.flatnonzero(np.bincount(xs, minlength=pixels.shape[1]) >= 0.4 * pixels.shape[0])
    assert tall.size > 0, "the marker does not span the plot's height"
    assert tall.max() - tall.min() <= 6, "the marker is not one vertical line"
    assert np.bincount(ys, minlength=pixels.shape[0]).max() <= 12, "a red line runs along the plot"
    # uPlot's default axis font; the axis size minus its ticks (10 px) and gap (5 px) must hold the label
    width = page.evaluate("""() => { const c = document.createElement('canvas').getContext('2d');
        c.font = '12px system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue", sans-serif';
        return c.measureText('-10,000').width; }""")
    assert width <= _AXES[1].get("size", 50) - 15, (width, _AXES[1])      # uPlot's default size is 50 px


def test_history_plots_show_the_crossing_and_the_approach_on_request(tab):
    """By default the plots and the playback loop start half a second before the front axle reaches the
    deck (the approach, three quarters of a run, is simulated but not replayed); "Show approach" in the
    page plots and plays the whole run."""
    from explorer.panels import APPROACH_SHOWN_S

    page, session = tab
    run = session.run
    res = run.result
    enter = float(np.interp(0.0, res.front_position, res.time))
    first = lambda: session.panels.contact_plot.data[0][0]                      # noqa: E731
    assert enter - APPROACH_SHOWN_S - res.dt <= first() <= enter - APPROACH_SHOWN_S + res.dt
    assert all(handle.data[0][0] == first() for handle in session.panels.moment_plots.values())
    assert session.panels.contact_plot.data[0][-1] == res.time[-1]
    assert session.playback.start == first()                                   # the loop starts there too
    page.get_by_label("Show approach").check()
    wait_for(lambda: first() == 0.0, what="the plots to start at t = 0")
    assert all(handle.data[0][0] == 0.0 for handle in session.panels.moment_plots.values())
    assert session.playback.start == 0.0
    page.get_by_label("Show approach").uncheck()
    wait_for(lambda: first() > 0.0, what="the plots to leave the approach out again")
    assert session.playback.start == first()


def test_a_click_on_an_axle_in_the_legend_hides_and_shows_its_force(tab):
    """Per-axle toggles: clicking an axle in the contact plot's legend hides its force line, clicking
    again shows it (uPlot's legend, in the real page)."""
    from PIL import Image

    from explorer.panels import SERIES_COLOURS

    page, session = tab
    plot = page.locator(".uplot", has_text="Contact force per axle")
    canvas = plot.locator("canvas")
    scroll_into_view(canvas, "the contact plot")
    red, green, blue = (int(SERIES_COLOURS[0][k:k + 2], 16) for k in (1, 3, 5))     # axle 1's colour

    def axle_1_pixels() -> int:             # -1: the plot's element was replaced while being taken
        shot = element_screenshot(canvas)
        if shot is None:
            return -1
        pixels = np.asarray(Image.open(io.BytesIO(shot)).convert("RGB")).astype(int)
        close = (np.abs(pixels[..., 0] - red) < 25) & (np.abs(pixels[..., 1] - green) < 25) \
            & (np.abs(pixels[..., 2] - blue) < 25)
        return int(close.sum())

    wait_for(lambda: axle_1_pixels() > 50, what="axle 1's force drawn")
    item = plot.locator(".u-legend .u-series").filter(has_text="axle 1")
    item.click()
    wait_for(lambda: axle_1_pixels() == 0, what="axle 1's force hidden")
    item.click()
    wait_for(lambda: axle_1_pixels() > 50, what="axle 1's force shown again")


def test_readout_shows_the_design_code_allowances_and_the_shear_next_to_the_supports(tab):
    """The readout in the page: this run's factors beside every code's 1 + allowance (engine.codes), a mark
    where a factor exceeds an allowance, EN 1991-2's note, and per section next to a support the engine's
    static and total largest shear (kN) and their ratio."""
    from engine.codes import EN_1991_2_NOTE, allowance_table
    from explorer.panels import EXCEEDS

    page, session = tab
    wait_for(session.settled, what="the session to settle")
    run = session.run
    assert run.factors.shear
    factors = {n: float(v[0]) for n, v in run.factors.values.items()}
    table = allowance_table(run.model, run.scenario.vehicle)
    rows = ["\t".join(["this run", *(f"{v:.3f}" for v in factors.values())])]
    for code, row in table.items():
        rows.append("\t".join([code, *(f"{row[n]:.3f}" + (f" {EXCEEDS}" if factors[n] > row[n] else "")
                                       for n in factors)]))
    for name, s in run.factors.shear.items():
        rows.append("\t".join([name, f"{s.x:.2f}", f"{s.static_max_shear / 1e3:.1f}",
                               f"{float(s.total_max_shear[0]) / 1e3:.1f}", f"{float(s.factor[0]):.3f}"]))
    wait_for(lambda: all(row in readout(page) for row in rows), what="the code and shear rows of the run shown")
    text = readout(page)
    assert EN_1991_2_NOTE in text and "Shear next to the supports" in text
    # a run whose factor exceeds the fatigue allowance is marked there, and only where it does
    marks = [(code, n) for code, row in table.items() for n in factors if factors[n] > row[n]]
    assert text.count(EXCEEDS) == len(marks) + 1          # + the legend's


def test_force_arrows_are_labelled_with_the_engine_force_in_kn_and_the_panel_gives_the_scale(tab):
    """Every axle's contact-force arrow carries a label with its tyre force (kN) at the step shown —
    the engine's contact force (the scene node the page draws; viser draws label text on the canvas, not
    in the page's text) — placed at the arrow's upper end, and the View folder says how many kN a metre
    of arrow is."""
    page, session = tab
    if session.playback.playing:
        page.get_by_role("button", name="Pause").click()
        wait_for(lambda: not session.playback.playing, what="pause")
    run = session.run
    res = run.result
    assert geo.ARROW_NOTE in readout(page) and "1 m of arrow = 100 kN" in geo.ARROW_NOTE
    assert geo.ARROW_M_PER_N == 1.0 / 100e3
    labels = session.view.force_labels
    assert len(labels) == run.scenario.vehicle.n_axles
    for fraction in (0.3, 0.7):                            # two steps: the labels follow the forces
        k = int(np.argmin(np.abs(res.front_position - fraction * run.model.length)))
        session.playback.seek(float(res.time[k]))
        wait_for(lambda k=k: session.view.step == k, what="the scene at the step sought")
        forces = res.contact_forces[0, k]
        assert [h.text for h in labels] == [f"{f / 1e3:.1f} kN" for f in forces]
        pose = session.last_pose
        for h, f, contact in zip(labels, forces, pose.contact):
            assert h.position[0] == pytest.approx(contact[0])
            assert h.position[2] == pytest.approx(contact[2] + max(f * geo.ARROW_M_PER_N, 0.05) + 0.15)


def road_clearance(session) -> float:
    """The least height (m) of the scene's road strips above what is under them: the deck's top (from the
    deck's vertices, in the same frame) on the deck, the embankments' top (``-ROAD_LAYER``) off it."""
    deck = session.view.deck.vertices.reshape(-1, 4, 3)
    road_deck = session.view.roads["deck"].vertices.reshape(-1, 2, 3)
    on_deck = road_deck[:, :, 2] - np.interp(road_deck[:, 0, 0], deck[:, 0, 0], deck[:, 0, 2])[:, None]
    off_deck = [session.view.roads[name].vertices[:, 2] + geo.ROAD_LAYER for name in ("approach", "exit")]
    return float(min(on_deck.min(), *(z.min() for z in off_deck)))


def test_each_roughness_class_starts_with_a_road_exaggeration_that_keeps_the_road_above_the_deck(tab):
    """Choosing a roughness class in the page sets the road exaggeration to the class's default, computed
    from the road heights shown: every exaggerated road height of the scene's strips stays above the deck's
    top (the deck's vertices, a fortiori above its underside; the embankments' top off the deck), smoother
    classes exaggerated more; a value the user sets that digs the road into the deck gets a warning."""
    from explorer.panels import ROAD_EXAGGERATION
    from explorer.scene_view import shown_road_heights

    page, session = tab
    if session.playback.playing:
        page.get_by_role("button", name="Pause").click()
        wait_for(lambda: not session.playback.playing, what="pause")
    found = session.run_settings
    original = found.road
    warning = "the road goes into the deck"
    defaults = {}
    for road in "ABCDE":
        choose(page, "Roughness", road)
        run = wait_run(session, lambda s, road=road: s.road == road, f"the class {road} run")
        wait_for(lambda run=run: session.view.run is run, what="the scene to show the new run")
        wait_stream_passes(session, 3)
        expected = geo.default_road_scale(shown_road_heights(run), True, ROAD_EXAGGERATION[1])
        assert session.view.scale.road == expected and session.panels.road_scale.value == expected
        defaults[road] = expected
        assert road_clearance(session) > 0.0                      # above the deck's top and the embankments'
        deck = session.view.deck.vertices.reshape(-1, 4, 3)
        road_deck = session.view.roads["deck"].vertices.reshape(-1, 2, 3)
        underside = np.interp(road_deck[:, 0, 0], deck[:, 0, 0], deck[:, 2, 2])
        assert np.all(road_deck[:, :, 2] > underside[:, None])
        assert warning not in readout(page)
    assert defaults["A"] > defaults["C"] > defaults["E"] >= 1
    # class E at the largest exaggeration the slider allows: the road dips into the deck, and the panel says so
    slider(page, 3).focus()
    page.keyboard.press("End")
    wait_for(lambda: session.view.scale.road == ROAD_EXAGGERATION[1], what="the largest road exaggeration")
    wait_stream_passes(session, 3)                                # the deck's strip redrawn at that scale
    assert session.panels.road_scale.value == ROAD_EXAGGERATION[1]
    page.get_by_text(warning, exact=False).wait_for()
    assert road_clearance(session) < 0.0                          # it does dig in
    # a new profile of the same class keeps the user's choice; another class brings its default back
    seed = session.run_settings.seed
    page.get_by_role("button", name="New profile").click()
    run = wait_run(session, lambda s: s.seed != seed and s.road == "E", "the new class E profile")
    wait_for(lambda: session.view.run is run, what="the scene to show the new profile")
    assert session.view.scale.road == ROAD_EXAGGERATION[1] and session.road_scale_chosen
    choose(page, "Roughness", original)
    run = wait_run(session, lambda s: s.road == original, "the original class again")
    wait_for(lambda: session.view.run is run and warning not in readout(page), what="the warning to go")
    assert not session.road_scale_chosen
    session.panels.seed.value = str(found.seed)                       # leave the tab's profile as it was
    session.request(seed=found.seed, profile=found.profile)
    wait_run(session, lambda s: s == found, "the tab's settings as found")


def bump_unilateral(page, session):
    """Choose, in the page, unilateral tyres over a 10 cm bump; returns the run once it is on screen."""
    choose(page, "Roughness", "bump")
    slider(page, 1).focus()
    page.keyboard.press("End")                               # a 10 cm bump
    choose(page, "Tyre contact", "unilateral")
    run = wait_run(session, lambda s: s.road == "bump" and s.bump_height == 0.10 and s.contact == "unilateral",
                   "the unilateral run over the 10 cm bump")
    wait_for(lambda: session.view.run is run and session.view.events, what="the scene of the bump run")
    return run


def restore(page, session, found) -> None:
    """Back to the tab's settings ``found`` after :func:`bump_unilateral`."""
    choose(page, "Tyre contact", found.contact)
    choose(page, "Roughness", found.road)
    session.panels.bump.value = found.bump_height * 100
    session.request(bump_height=found.bump_height)
    wait_run(session, lambda s: s == found, "the tab's settings as found")


def test_lift_offs_are_marked_on_the_road_and_the_gap_is_drawn_under_a_lifted_wheel(tab):
    """Unilateral tyres over a 10 cm bump (chosen in the page): a red marker on the road where every lift-off
    of the Loss of contact list starts and a green one where it ends, standing on the road surface drawn
    (the surface the wheels rest on, deck deflection included); at the step of a flight's largest gap a segment from
    the road surface up to the lifted wheel's bottom, as long as the engine's gap; none with every wheel down."""
    from explorer.panels import contact_events, event_label

    page, session = tab
    found = session.run_settings
    if session.playback.playing:
        page.get_by_role("button", name="Pause").click()
        wait_for(lambda: not session.playback.playing, what="pause")
    run = bump_unilateral(page, session)
    res = run.result
    events = contact_events(run)
    assert events and session.view.events == events

    def road_z(x):     # the displayed road surface the wheels rest on, at the step shown
        return geo.surface_height(np.asarray(x, dtype=float), run.road.x, run.road.heights[0], run.model.x_nodes,
                                  res.deflection[0, session.view.step], session.view.scale)

    flight = max(events, key=lambda e: e["max_gap"])
    choose(page, "Loss of contact", event_label(flight))
    wait_for(lambda: not session.playback.playing and session.playback.t == flight["t_start"],
             what="the playback at the chosen lift-off")
    axle = flight["axle"] - 1
    inside = (res.time >= flight["t_start"]) & (res.time <= flight["t_end"])
    k = int(np.flatnonzero(inside)[np.argmax(-res.compression[0, inside, axle])])
    session.playback.seek(float(res.time[k]))
    wait_for(lambda: session.view.step == k, what="the step of the flight's largest gap")
    gap = -res.compression[0, k, axle]
    assert gap == pytest.approx(flight["max_gap"]) and gap > 0.01
    marks = session.view.lift_marks
    assert marks.visible
    xs = [e["x_start"] for e in events] + [e["x_end"] for e in events]
    np.testing.assert_allclose(marks.points[:, 0, 0], xs)
    np.testing.assert_allclose(marks.points[:, 0, 2], road_z(xs), atol=1e-6)    # on the road drawn
    np.testing.assert_allclose(marks.points[:, 1, 2] - marks.points[:, 0, 2], geo.LIFT_MARK_HEIGHT)
    assert [tuple(c) for c in marks.colors[:, 0]] == [geo.LIFT_START_COLOUR] * len(events) + \
        [geo.LIFT_END_COLOUR] * len(events)
    assert session.view.gaps.visible
    lifted = np.flatnonzero(res.compression[0, k] < 0)
    segments = session.view.gaps.points
    assert len(segments) == len(lifted)
    (mine,) = [s for s in segments if s[0, 0] == pytest.approx(res.axle_positions[k, axle])]
    assert mine[0, 2] == pytest.approx(road_z(res.axle_positions[k, axle]), abs=1e-6)      # from the road …
    assert mine[1, 2] - mine[0, 2] == pytest.approx(gap)                                   # … over the gap …
    wheel_centre = session.view.axle_rods[axle].position
    assert mine[1, 2] == pytest.approx(wheel_centre[2] - geo.WHEEL_RADIUS)                 # … to the wheel
    down = int(np.flatnonzero(res.time < flight["t_start"] - 0.1)[-1])                    # every wheel down
    assert (res.compression[0, down] > 0).all()
    session.playback.seek(float(res.time[down]))
    wait_for(lambda: session.view.step == down and not session.view.gaps.visible, what="no gap with the wheels down")
    restore(page, session, found)


def test_a_chosen_loss_of_contact_plays_in_slow_motion_then_at_the_users_rate(tab):
    """Choosing a flight in the Loss of contact list and pressing Play (in the page) plays it, from a little
    before to a little after, at the slow-motion rate — the clock says so — and then at the user's rate."""
    from explorer.controls import SLOW_MOTION_PAD_S, SLOW_MOTION_RATE
    from explorer.panels import contact_events, event_label

    page, session = tab
    found = session.run_settings
    if session.playback.playing:
        page.get_by_role("button", name="Pause").click()
        wait_for(lambda: not session.playback.playing, what="pause")
    run = bump_unilateral(page, session)
    user_rate = session.playback.rate
    assert user_rate != SLOW_MOTION_RATE
    flight = contact_events(run)[-1]
    choose(page, "Loss of contact", event_label(flight))
    window = (flight["t_start"] - SLOW_MOTION_PAD_S, flight["t_end"] + SLOW_MOTION_PAD_S, SLOW_MOTION_RATE)
    wait_for(lambda: session.playback.t == flight["t_start"] and session.playback.slow == window,
             what="the playback at the chosen flight, its slow-motion window ahead")
    assert not session.playback.playing and session.playback.current_rate == SLOW_MOTION_RATE
    page.get_by_text(f"slow motion {SLOW_MOTION_RATE:g}×", exact=False).wait_for()       # the clock says so
    clock = session.playback
    steps = []                        # every advance of the streaming thread: (t before, wall s, t after)
    advance = clock.advance

    def recorded(wall_dt):
        before = clock.t
        after = advance(wall_dt)
        steps.append((before, wall_dt, after))
        return after
    clock.advance = recorded          # the streaming thread's own calls, whatever the machine's speed
    try:
        page.get_by_role("button", name="Play").click()
        wait_for(lambda: clock.slow is None and steps and steps[-1][0] > window[1],
                 what="the slow-motion window to be played, and a step after it")
    finally:
        del clock.advance
    moving = [(a, dt, b) for a, dt, b in steps if b > a]
    slow = [(a, dt, b) for a, dt, b in moving if window[0] <= a and b < window[1]]
    after = [(a, dt, b) for a, dt, b in moving if a >= window[1] and b < clock.duration]
    assert slow and after
    for a, dt, b in slow:                                         # inside the window: the slow rate
        assert b - a == pytest.approx(dt * SLOW_MOTION_RATE, rel=1e-6, abs=1e-12)
    for a, dt, b in after:                                        # after it: the user's rate again
        assert b - a == pytest.approx(dt * user_rate, rel=1e-6, abs=1e-12)
    assert clock.rate == user_rate and clock.current_rate == user_rate
    page.get_by_role("button", name="Pause").click()
    wait_for(lambda: not session.playback.playing, what="pause")
    restore(page, session, found)


def test_a_saved_recording_is_also_offered_as_a_browser_download(tab, app, tmp_path):
    """Save rerun recording (clicked in the page) writes the file and offers it to the browser: the
    notification's link downloads a file whose bytes are those of the file saved."""
    page, session = tab
    if not page.get_by_role("button", name="Save rerun recording").is_visible():
        page.get_by_text("Recording", exact=True).click()
    before = len(session.saved)
    page.get_by_role("button", name="Save rerun recording").click()
    wait_for(lambda: len(session.saved) > before, what="the recording to be saved")
    path = session.saved[-1]
    link = page.locator("a[download]", has_text=path.name)
    link.wait_for()
    with page.expect_download() as info:
        link.click()
    download = info.value
    assert download.suggested_filename == path.name
    target = tmp_path / "downloaded.rrd"
    download.save_as(target)
    assert target.read_bytes() == path.read_bytes() and target.stat().st_size > 1000
    verified = rerun_cli(tmp_path, "rrd", "verify", str(target))
    assert verified.returncode == 0, verified.stderr
    page.get_by_text("also offered as a download").wait_for()
    close = page.locator(".mantine-Notification-root", has=link).locator(".mantine-Notification-closeButton")
    if close.count():                 # leave the page without the notification
        close.first.click()


def test_every_run_shown_adds_its_main_factor_at_its_speed_to_the_speed_curve(browser, app):
    """Three runs at three speeds (the slider moved in the page, one step at a time) make one series of
    three points on the Speed curve whose values are the engine's SDAF1 of those runs (2×15 m), the
    current run marked; a run at a speed already plotted replaces its point. Its own tab: the curve
    starts empty, and the module's tab is left as it was."""
    context, page, session = open_tab(browser, app)
    try:
        runs = {80.0: session.run}
        assert session.run_settings.speed_kmh == 80.0
        for speed, key in ((81.0, "ArrowRight"), (82.0, "ArrowRight")):
            slider(page, 0).focus()
            page.keyboard.press(key)
            runs[speed] = wait_run(session, lambda s, v=speed: s.speed_kmh == v, f"the run at {speed:g} km/h")
        wait_for(lambda: len(next(iter(session.speed_curves.values()), {})) == 3, what="three points")
        (label,) = session.speed_curves
        assert label == "15+15 m · 2-axle · B: SDAF1"
        expected = {v: float(run_scenario(run.scenario).factors.values["SDAF1"][0]) for v, run in runs.items()}
        assert session.speed_curves[label] == pytest.approx(expected, rel=1e-12)
        speeds, values, now = session.panels.speed_curve_plot.data      # what the page was sent
        np.testing.assert_array_equal(speeds, [80.0, 81.0, 82.0])
        np.testing.assert_allclose(values, [expected[v] for v in (80.0, 81.0, 82.0)], rtol=1e-12)
        np.testing.assert_array_equal(np.isnan(now), [True, True, False])   # the run shown: 82 km/h
        assert now[2] == values[2]
        page.get_by_text("Factor vs speed (every run shown)").wait_for()
        slider(page, 0).focus()
        page.keyboard.press("ArrowLeft")              # back to 81 km/h: its point is replaced, not added
        wait_run(session, lambda s: s.speed_kmh == 81.0 and len(session.shown) == 4, "the run at 81 km/h again")
        wait_for(lambda: np.isfinite(session.panels.speed_curve_plot.data[2][1]), what="the marker at 81 km/h")
        speeds, values, now = session.panels.speed_curve_plot.data
        np.testing.assert_array_equal(speeds, [80.0, 81.0, 82.0])
        assert values[1] == pytest.approx(expected[81.0], rel=1e-12)
    finally:
        context.close()


@pytest.mark.parametrize("name", ["Paper: simply supported 15 m, 5-axle, class A, 80 km/h",
                                  "Paper: 2×15 m, 2-axle, class B, critical 86.4 km/h",
                                  "Teaching: sprung mass over a 5 cm bump, 80 km/h"])
def test_a_lecture_preset_chosen_in_the_page_sets_exactly_its_case_and_runs_it(browser, app, name):
    """Choosing a Lecture preset in the page sets the session's settings to exactly that case (modes and
    tyre contact stay the server's), the controls show it and the run shown is it (the engine's
    numbers). Its own tab: the module's tab is left as it was."""
    from explorer import session as ss

    context, page, session = open_tab(browser, app)
    try:
        base = session.settings
        expected = base.replace(**ss.LECTURE_PRESETS[name])
        assert expected != base
        choose(page, "Lecture preset", name)
        run = wait_run(session, lambda s: s == expected, f"the run of {name!r}")
        assert session.settings == expected
        sc = run.scenario
        assert sc.vehicle.name == expected.vehicle and run.model.bridge.spans == expected.spans
        assert sc.speed_kmh == pytest.approx(expected.speed_kmh)
        assert sc.road == ss.road_spec(expected) and sc.modes == base.modes and sc.contact == base.contact
        reference = run_scenario(sc)
        np.testing.assert_array_equal(run.result.moments, reference.result.moments)
        p = session.panels
        layout = next(k for k, v in ss.LAYOUTS.items() if v == sc.bridge.name)
        assert (p.vehicle.value, p.road.value, p.speed.value, p.layout.value) == (
            expected.vehicle, expected.road, expected.speed_kmh, layout)
        shown = f"{sc.vehicle.name} on {sc.bridge.name} at {sc.speed_kmh:.0f} km/h"
        wait_for(lambda: shown in readout(page), what="its readout")
        if expected.speed_kmh != round(expected.speed_kmh):     # a critical speed: the field shows its decimals
            page.wait_for_function("v => [...document.querySelectorAll('input')].some(i => i.value === v)",
                                   arg=f"{expected.speed_kmh:g}")
        wait_for(session.settled, what="the session to settle")
        assert session.run_settings == expected          # nothing else ran after it
        assert p.preset.value == name
        slider(page, 0).focus()
        page.keyboard.press("ArrowRight")                 # a control moved: the case is no longer the preset
        wait_run(session, lambda s: s.speed_kmh > expected.speed_kmh, "the run one step faster")
        wait_for(lambda: p.preset.value == ss.NO_PRESET, what="the preset list to show none")
    finally:
        context.close()


_PANEL_LOOK = """() => { const p = document.querySelector("[data-testid='floating-panel']");
  const label = [...p.querySelectorAll('label')].find(l => l.textContent.includes('Speed [km/h]'));
  const text = [...p.querySelectorAll('p')].find(l => l.textContent.includes('Factors:'));
  return {width: p.getBoundingClientRect().width, label: parseFloat(getComputedStyle(label).fontSize),
          text: parseFloat(getComputedStyle(text).fontSize)}; }"""


def test_projector_mode_enlarges_the_panel_fonts_and_plot_lines_and_restores_them(browser, app):
    """Projector mode (checked in the page) renders the panel wider (600 px) with larger label and text
    fonts (computed in the browser) and every plot's lines 2.5× as thick (the series the page is sent);
    unchecking it restores exactly what was rendered before. In a tab of a lecture-hall laptop's size,
    1400 × 900 (the Plots panel, 400 px, and the 600 px panel leave the scene 400 px)."""
    context, page, session = open_tab(browser, app, {"width": 1400, "height": 900})
    try:
        _projector_mode(page, session)
    finally:
        context.close()


def _projector_mode(page, session) -> None:
    from explorer.panels import PANEL_WIDTH_PX, PROJECTOR_LINE_SCALE, PROJECTOR_WIDTH_PX

    p = session.panels
    before = page.evaluate(_PANEL_LOOK)
    assert before["width"] == PANEL_WIDTH_PX
    widths = {id(h): [s.get("width") for s in h.series] for h in p.uplots()}
    box = page.get_by_role("checkbox", name="Projector mode")
    box.click()
    page.wait_for_function(f"() => ({_PANEL_LOOK})().width === {PROJECTOR_WIDTH_PX}")
    page.wait_for_function(f"() => ({_PANEL_LOOK})().label > {before['label']} + 3")
    after = page.evaluate(_PANEL_LOOK)
    assert after["text"] >= before["text"] + 5 and after["label"] >= before["label"] + 3
    wait_for(lambda: p.line_scale == PROJECTOR_LINE_SCALE, what="the thicker plot lines")
    for h in p.uplots():
        assert [s.get("width") for s in h.series] == [
            None if w is None else w * PROJECTOR_LINE_SCALE for w in widths[id(h)]]
    box.click()
    page.wait_for_function(f"() => ({_PANEL_LOOK})().width === {PANEL_WIDTH_PX}")
    page.wait_for_function(f"() => ({_PANEL_LOOK})().label === {before['label']}")
    assert page.evaluate(_PANEL_LOOK) == before
    wait_for(lambda: p.line_scale == 1.0, what="the plot lines back")
    assert {id(h): [s.get("width") for s in h.series] for h in p.uplots()} == widths
    assert not box.is_checked()
