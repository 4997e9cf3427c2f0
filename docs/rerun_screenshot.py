"""Make docs/rerun.png and docs/rerun-sweep.png: recordings shown in rerun's web viewer in headless chromium.

Run from the repository root with a Python that has vbi-explorer and playwright installed
(chromium at /usr/bin/chromium; never ``playwright install``)::

    python docs/rerun_screenshot.py

It sweeps the 5-axle truck over continuous-2x15 (class B, 60..120 km/h, 10 profiles),
records the sweep and the critical-HDAF crossing, serves each file with
``rerun FILE.rrd --web-viewer`` on 127.0.0.1 and screenshots the page. Not part of the tests.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from playwright.sync_api import sync_playwright

from engine.presets import load_bridge, load_vehicle
from engine.study import critical_runs, sweep
from explorer.recording import record_critical, save_sweep_recording

CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--no-first-run", "--disable-quic"]
DOCS = Path(__file__).resolve().parent


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def shoot(rrd: Path, out: Path, home: Path, time_fraction: float | None = None) -> None:
    web, grpc = free_port(), free_port()
    rerun = Path(sys.executable).with_name("rerun")
    env = dict(os.environ, HOME=str(home), RERUN="off", BROWSER="true")
    viewer = subprocess.Popen([str(rerun), str(rrd), "--web-viewer", "--bind", "127.0.0.1",
                               "--web-viewer-port", str(web), "--port", str(grpc), "--renderer", "webgl"],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        time.sleep(3)
        url = f"http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy&renderer=webgl"
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1600, "height": 1000})
            page.goto(url, wait_until="domcontentloaded")
            page.wait_for_selector("canvas", state="attached", timeout=60_000)
            time.sleep(20)  # software WebGL on two cores: let the viewer load and lay out
            if time_fraction is not None:  # click the collapsed time panel's bar to pick an instant
                page.mouse.click(265 + time_fraction * (1392 - 265), 985)
                time.sleep(8)
            page.screenshot(path=str(out), timeout=120_000)
            browser.close()
    finally:
        os.killpg(viewer.pid, signal.SIGTERM)
        viewer.wait()


def main() -> None:
    result = sweep(load_bridge("continuous-2x15"), load_vehicle("5-axle"), "B", [60, 70, 80, 90, 100, 110, 120],
                   n_profiles=10)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sweep_file = save_sweep_recording(result, tmp / "sweep.rrd")
        paths = record_critical(result, critical_runs(result), tmp)
        hdaf = next(p for p in paths if "_HDAF_" in p.name)
        shoot(hdaf, DOCS / "rerun.png", tmp, time_fraction=0.75)
        shoot(sweep_file, DOCS / "rerun-sweep.png", tmp)
    print("wrote", DOCS / "rerun.png", DOCS / "rerun-sweep.png")


if __name__ == "__main__":
    main()
