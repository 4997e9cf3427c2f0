"""A lecture hall's tabs come and go: every session is released when its client disconnects, and the
server's memory does not grow round after round (in-process websocket clients speaking viser's
protocol, as in `vbi bench --explorer`)."""

from __future__ import annotations

import gc
import os
import threading
import weakref

from waiting import wait_until

from explorer.app import ExplorerApp
from explorer.bench_explorer import _drain, _free_port
from explorer.client_session import ClientSession

CLIENTS, ROUNDS = 10, 4


def _rss_mib() -> float:
    with open(f"/proc/{os.getpid()}/status") as status:
        return next(int(line.split()[1]) for line in status if line.startswith("VmRSS")) / 1024


def _released(refs) -> bool:
    gc.collect()
    return all(ref() is None for ref in refs)


def test_sessions_are_released_on_disconnect_and_memory_stays_level(monkeypatch):
    refs: list = []
    init = ClientSession.__init__

    def tracked(self, *args, **kwargs):
        init(self, *args, **kwargs)
        refs.append(weakref.ref(self))

    monkeypatch.setattr(ClientSession, "__init__", tracked)
    port = _free_port()
    app = ExplorerApp(port=port)
    levels = []
    try:
        for round_ in range(ROUNDS + 1):          # round 0 fills the per-process caches (models, roads)
            stop = threading.Event()
            clients = [threading.Thread(target=_drain, args=(f"ws://127.0.0.1:{port}", stop, [0]), daemon=True)
                       for _ in range(CLIENTS)]
            for client in clients:
                client.start()
            wait_until(lambda: len(app.sessions) == CLIENTS and all(s.run is not None for s in app.sessions.values()),
                       what=f"{CLIENTS} sessions showing their first run")
            stop.set()
            for client in clients:
                client.join()
            wait_until(lambda: not app.sessions, what="every session to be closed")
            wait_until(lambda: _released(refs), what="every closed session to be freed")
            levels.append(_rss_mib())
    finally:
        app.stop()
    assert len(refs) == CLIENTS * (ROUNDS + 1)
    # no growth after the caches are filled: every later round ends within 10 % of the first
    assert max(levels[1:]) < 1.10 * levels[0], levels
