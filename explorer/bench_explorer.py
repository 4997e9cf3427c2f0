"""``vbi bench --explorer``: responsiveness of the explorer server.

* *control change → new run ready*: the time from a session receiving a new speed (what a
  slider move delivers to the server) to the new run being swapped into that session's scene
  (simulation, scene rebuild, plots and readouts queued), while all clients are streaming;
* *frame rate*: scene frames per second streamed by each session with ``clients`` connected
  (the crossings loop without their 1 s hold at the end, during which nothing moves), and the
  message windows each client received per second: a frame reaches a browser in one window (viser
  sends a frame's updates together); frames drawn faster than viser's sender can send them are
  merged in its buffer, and only the windows reach the browser.

The clients are in-process websocket clients speaking viser's protocol that receive (and
discard) every message, so the server does all of its real work — scene updates, message
serialisation and compression, sending — without browsers (a browser's rendering is not the
server's cost, and headless chromium would take the two cores from the server).
"""

from __future__ import annotations

import socket
import statistics
import threading
import time


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _drain(url: str, stop: threading.Event, received: list) -> None:
    import viser
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    import msgspec

    hello = msgspec.msgpack.encode({   # viser counts a client as connected at its first camera message
        "type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0), "position": (0.0, -40.0, 10.0), "fov": 1.3,
        "near": 0.01, "far": 1000.0, "image_height": 720, "image_width": 1200, "look_at": (15.0, 0.0, 0.0),
        "up_direction": (0.0, 0.0, 1.0)})
    with connect(url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None, open_timeout=30) as ws:
        ws.send(hello)
        while not stop.is_set():
            try:
                message = ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            except ConnectionClosed:
                return
            received[0] += len(message)
            if len(received) > 1:       # the message windows too: one per frame that reaches the client
                received[1] += 1


def _wait(condition, timeout: float = 60.0, app=None) -> None:
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            status = [s.panels.status.content for s in app.sessions.values()] if app else []
            raise TimeoutError(f"explorer benchmark: the server did not respond in time {status}")
        time.sleep(0.002)


LECTURE_HALL = 30   # clients


def targets(clients: int) -> tuple[float, float]:
    """(every control change → run ready, s; frames per second per client): a small group (≤ 5 tabs)
    should see no lag; a lecture hall of :data:`LECTURE_HALL` is served if it stays usable."""
    return (0.100, 30.0) if clients <= 5 else (0.500, 10.0)


def run_explorer_benchmarks(repeat: int = 7, clients: int = 5, seconds: float = 5.0) -> dict:
    """Run the explorer cases; returns a JSON-ready dict (times in s, rates in frames/s)."""
    from .app import ExplorerApp

    app = ExplorerApp(port=_free_port())
    stop = threading.Event()
    received = [[0, 0] for _ in range(clients)]
    threads = [threading.Thread(target=_drain, args=(app.url.replace("http", "ws"), stop, received[i]), daemon=True)
               for i in range(clients)]
    try:
        for thread in threads:
            thread.start()
        _wait(lambda: len(app.sessions) == clients and all(s.run is not None for s in app.sessions.values()), app=app)
        sessions = list(app.sessions.values())
        time.sleep(1.0)   # every stream running
        latencies = []
        session = sessions[0]
        for i in range(repeat + 1):
            speed = 81.0 + i
            start = time.perf_counter()
            session.request(speed_kmh=speed)
            _wait(lambda: session.run_settings.speed_kmh == speed)
            latencies.append(time.perf_counter() - start)
        latencies = latencies[1:]   # the first one warms up
        for s in sessions:   # count streaming, not the 1 s pause at the end of each crossing
            s.playback.hold_s = 0.0
        counts = [s.frames.count for s in sessions]
        sent = [list(r) for r in received]
        start = time.perf_counter()
        time.sleep(seconds)
        elapsed = time.perf_counter() - start
        fps = [(s.frames.count - c) / elapsed for s, c in zip(sessions, counts)]
        mbytes = [(r[0] - b[0]) / elapsed / 1e6 for r, b in zip(received, sent)]
        windows = [(r[1] - b[1]) / elapsed for r, b in zip(received, sent)]
        case = session.run_settings
    finally:
        stop.set()
        app.stop()
        for thread in threads:
            thread.join(timeout=5)
    return {
        "case": {"bridge_spans_m": list(case.spans), "vehicle": case.vehicle, "road": case.road,
                 "clients": clients, "seconds": seconds},
        "control_to_run_ready": {"median_s": statistics.median(latencies), "min_s": min(latencies),
                                 "max_s": max(latencies), "repeat": repeat, "swaps_s": latencies,
                                 "target_max_s": targets(clients)[0]},
        "frame_rate": {"per_client_fps": fps, "min_fps": min(fps), "target_fps": targets(clients)[1],
                       "per_client_mb_per_s": mbytes, "per_client_received_per_s": windows,
                       "min_received_per_s": min(windows)},
    }


def format_text(results: dict) -> str:
    c, lat, fr = results["case"], results["control_to_run_ready"], results["frame_rate"]
    return "\n".join([
        f"explorer: {c['vehicle']} on spans {'+'.join(f'{s:g}' for s in c['bridge_spans_m'])} m, road {c['road']}, "
        f"{c['clients']} clients streaming",
        f"  control change -> new run ready: median {lat['median_s'] * 1e3:6.1f} ms  (min {lat['min_s'] * 1e3:.1f} ms, "
        f"max {lat['max_s'] * 1e3:.1f} ms over {lat['repeat']}; "
        f"target: every swap <= {lat['target_max_s'] * 1e3:.0f} ms)",
        f"  frame rate per client: min {fr['min_fps']:.1f} fps  (median "
        f"{statistics.median(fr['per_client_fps']):.1f}; target >= {fr['target_fps']:.0f} fps; "
        f"received: min {fr['min_received_per_s']:.1f} message windows/s, median "
        f"{statistics.median(fr['per_client_received_per_s']):.1f}; "
        f"{statistics.mean(fr['per_client_mb_per_s']):.2f} MB/s each)",
    ])
