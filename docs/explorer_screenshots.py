"""Make the README's three explorer screenshots in headless chromium at 1400×900.

Run from the repository root with a Python that has vbi-explorer and playwright installed
(chromium at /usr/bin/chromium; never ``playwright install``)::

    python docs/explorer_screenshots.py [FOLDER]       # default: docs/

It starts the explorer on 127.0.0.1 and writes (PNG, 256 colours if a picture would exceed 380 kB):

* ``explorer-default.png`` — the default crossing (2-axle truck, continuous-2x15, class B, 80 km/h)
  paused with the truck over the internal support;
* ``explorer-lift-off.png`` — the simply supported span, unilateral tyres over the 10 cm bump (road
  exaggeration 3×), the first loss of contact chosen in the list and paused in mid-flight, the camera
  following the truck, the contact plot with its shaded interval in view;
* ``explorer-compare.png`` — compare mode: the simply supported span at 80 km/h kept as the reference
  (ghost beam and dashed series), the continuous bridge at the same speed shown against it.

Each picture is the whole window: the Plots panel at the left (unscrolled), the scene, the control panel
at the right (scrolled only where the page needed it for a click); the speed curve gains a series with
every case the script shows.

Not part of the tests (the browser tests check what these pictures show).
"""

from __future__ import annotations

import io
import socket
import sys
import time
from pathlib import Path

import numpy as np
from PIL import Image
from playwright.sync_api import sync_playwright

from explorer.app import ExplorerApp
from explorer.controls import _set_scale as set_scale

CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--no-first-run", "--disable-quic"]
VIEWPORT = {"width": 1400, "height": 900}
TIMEOUT_S = 120.0
MAX_BYTES = 380_000
LIFT_OFF_ROAD_SCALE = 3.0       # × road heights in the lift-off picture (the default 10× hides the wheel behind the bump)


def wait(condition, what: str):
    end = time.monotonic() + TIMEOUT_S
    while not condition():
        if time.monotonic() > end:
            raise SystemExit(f"explorer_screenshots: timed out waiting for {what}")
        time.sleep(0.05)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def save(page, path: Path) -> None:
    """Wait until two screenshots in a row are equal (the paused frame is drawn), then write it as a
    256-colour PNG."""
    shots = [None]

    def settled() -> bool:
        previous, shots[0] = shots[0], page.screenshot()
        return previous == shots[0]

    wait(settled, f"the picture of {path.name} to settle")
    image = Image.open(io.BytesIO(shots[0])).convert("RGB")
    image.save(path, optimize=True)
    if path.stat().st_size > MAX_BYTES:           # too large for the repository: 256 colours
        image.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)
    print(f"{path} ({path.stat().st_size / 1e3:.0f} kB)", flush=True)


def run_shown(session, predicate, what: str):
    wait(lambda: session.run_settings is not None and predicate(session.run_settings) and session.settled(), what)
    wait(lambda: session.panels._run is session.run, f"the plots of {what}")
    return session.run


def pause_at(page, session, t: float) -> None:
    if session.playback.playing:
        page.get_by_role("button", name="Pause").click()
    wait(lambda: not session.playback.playing, "pause")
    session.playback.seek(t)
    k = int(np.argmin(np.abs(session.run.result.time - t)))
    wait(lambda: session.view.step == k, "the paused step")


def choose(page, label: str, option: str) -> None:
    page.get_by_label(label).click()
    page.get_by_role("option", name=option, exact=True).click()


def main(argv: list[str]) -> int:
    folder = Path(argv[0]) if argv else Path(__file__).resolve().parent
    folder.mkdir(parents=True, exist_ok=True)
    app = ExplorerApp(host="127.0.0.1", port=free_port())
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
            page = browser.new_page(viewport=VIEWPORT)
            page.set_default_timeout(TIMEOUT_S * 1000)
            page.goto(app.url, wait_until="domcontentloaded")
            wait(lambda: app.sessions, "the tab to connect")
            session = next(iter(app.sessions.values()))
            page.get_by_text("Contact force per axle [kN]").wait_for()
            wait(lambda: session.run is not None and session.frames.count > 5, "the first run")
            close = page.locator(".mantine-Notification-closeButton")       # viser's "software WebGL" notice
            if close.count():
                close.first.click()

            # 1. the default crossing, the truck over the internal support
            res = session.run.result
            pause_at(page, session, float(np.interp(0.62 * session.run.model.length, res.front_position, res.time)))
            save(page, folder / "explorer-default.png")

            # 2. a loss of contact over the 10 cm bump on the simply supported span, unilateral tyres
            choose(page, "Span layout", "simply supported 15 m")
            choose(page, "Roughness", "bump")
            session.panels.bump.value = 10.0
            session.request(bump_height=0.10)
            choose(page, "Tyre contact", "unilateral")
            run_shown(session, lambda s: s.spans == (15.0,) and s.road == "bump" and s.bump_height == 0.10
                      and s.contact == "unilateral", "the bump run")
            wait(lambda: bool(session._events), "the losses of contact")
            session.panels.road_scale.value = LIFT_OFF_ROAD_SCALE       # the bump drawn 30 cm high: the wheel in view
            set_scale(session, road=LIFT_OFF_ROAD_SCALE)
            wait(lambda: session.view.scale.road == LIFT_OFF_ROAD_SCALE, "the road exaggeration")
            labels = list(session._events)
            if len(labels) > 1:                     # the list shows the first one: choose another one first
                choose(page, "Loss of contact", labels[1])
                wait(lambda: session.playback.t == session._events[labels[1]]["t_start"], "the second lift-off")
                choose(page, "Loss of contact", labels[0])
            else:
                session.playback.seek(session._events[labels[0]]["t_start"], pause=True)
            event = session._events[labels[0]]
            wait(lambda: session.playback.t == event["t_start"], "the playback at the lift-off")
            k = int(np.argmin(np.abs(session.run.result.time - event["t_start"])))
            wait(lambda: session.view.step == k, "the scene at the lift-off")
            session.playback.seek(0.5 * (event["t_start"] + event["t_end"]), pause=True)   # mid-flight
            k = int(np.argmin(np.abs(session.run.result.time - session.playback.t)))
            wait(lambda: session.view.step == k, "the scene in the flight")
            page.get_by_label("Follow truck").check()
            save(page, folder / "explorer-lift-off.png")
            page.get_by_label("Follow truck").uncheck()
            page.get_by_role("button", name="Home view").click()

            # 3. compare: simply supported (the reference) vs continuous at 80 km/h, class B
            choose(page, "Tyre contact", "bilateral")
            choose(page, "Roughness", "B")
            run_shown(session, lambda s: s.spans == (15.0,) and s.road == "B" and s.contact == "bilateral",
                      "the simply supported run")
            page.get_by_label("Compare").check()
            wait(lambda: session.ghost is not None, "the ghost beam")
            choose(page, "Span layout", "2×15 m")
            run = run_shown(session, lambda s: s.spans == (15.0, 15.0), "the continuous run")
            wait(lambda: session.panels.reference is not None and len(session.panels.moment_plots["C1"].data) == 5,
                 "the reference series")
            pause_at(page, session, float(np.interp(7.5, run.result.front_position, run.result.time)))
            save(page, folder / "explorer-compare.png")
            browser.close()
    finally:
        app.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
