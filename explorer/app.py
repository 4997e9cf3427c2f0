"""``vbi explore``: the viser server of the explorer, one :class:`ClientSession` per browser tab."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import viser

from . import session as ss
from .client_session import ClientSession
from .streaming import Streamer


class ExplorerApp:
    """A viser server whose every client gets its own session (controls, scenario, scene)."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8080, output_dir: Path | None = None,
                 modes: str | int = "auto", contact: str = "bilateral", event_run=None) -> None:
        self.event_run = event_run      # vbi explore --scenario: every tab shows this EventRun
        self.output_dir = Path(output_dir) if output_dir is not None else None
        self.settings = ss.Settings(modes=modes, contact=contact)     # every new tab starts from these
        self.server = viser.ViserServer(host=host, port=port, label="vbi-explorer", verbose=False)
        self.server.scene.set_up_direction("+z")
        self.server.gui.configure_theme(control_width="large", dark_mode=False)
        self.sessions: dict[int, ClientSession] = {}
        self.streamer = Streamer()      # one streaming thread for every tab
        self._lock = threading.Lock()
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)

    @property
    def url(self) -> str:
        host = self.server.get_host()
        return f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{self.server.get_port()}"

    def _connect(self, client: viser.ClientHandle) -> None:
        session = ClientSession(client, self.output_dir, self.settings, self.event_run, self.streamer)
        with self._lock:
            self.sessions[client.client_id] = session

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.close()

    def stop(self) -> None:
        with self._lock:
            sessions, self.sessions = list(self.sessions.values()), {}
        for session in sessions:
            session.close()
        self.streamer.stop()
        self.server.stop()


def serve(host: str = "127.0.0.1", port: int = 8080, output_dir: Path | None = None, modes: str | int = "auto",
          contact: str = "bilateral", event=None) -> int:
    """Run the explorer until Ctrl-C; prints the URL. Returns the exit status.

    The compiled kernel is loaded (or compiled, the first time after installing) before the URL is
    printed, so the first tab does not wait for it. With ``event`` (an :class:`engine.traffic.Event`,
    ``vbi explore --scenario``) the event is run once here and every tab shows it (:mod:`explorer.event_view`).
    """
    import sys

    from engine.warmup import warm_up

    print("vbi explore: loading the compiled kernel (the first time after installing it is compiled: half a minute to a minute)...",
          file=sys.stderr, flush=True)
    warm_up()
    event_run = None
    if event is not None:
        from engine.traffic import run_event

        print(f"vbi explore: running the event {event.name!r} ({len(event.vehicles)} vehicles)...",
              file=sys.stderr, flush=True)
        event_run = run_event(event)
    app = ExplorerApp(host, port, output_dir, modes, contact, event_run)
    print(f"vbi explore: open {app.url} in a browser (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        app.stop()
    return 0
