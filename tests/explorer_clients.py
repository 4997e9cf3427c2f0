"""An explorer server with in-process websocket clients speaking viser's protocol (as `vbi bench --explorer`)."""

from __future__ import annotations

import contextlib
import threading

from waiting import wait_until

from explorer.app import ExplorerApp
from explorer.bench_explorer import _drain, _free_port


@contextlib.contextmanager
def one_client():
    """``(app, session, stop)``: an explorer with one streaming client whose session shows its first run;
    ``stop.set()`` disconnects the client. The server is stopped on exit."""
    port = _free_port()
    app = ExplorerApp(port=port)
    stop = threading.Event()
    client = threading.Thread(target=_drain, args=(f"ws://127.0.0.1:{port}", stop, [0]), daemon=True)
    try:
        client.start()
        session = wait_until(lambda: next(iter(app.sessions.values()), None), what="the session")
        wait_until(lambda: session.run is not None, what="the first run")
        yield app, session, stop, client
    finally:
        stop.set()
        client.join(timeout=10)
        app.stop()
