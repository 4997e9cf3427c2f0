"""Explorer sessions without a browser: server-side validation, latest-request-wins, playback clock."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from engine.errors import InputError
from engine.scenario import KMH, run_scenario
from explorer import session as ss
from waiting import TIMEOUT_S, wait_until


@pytest.mark.parametrize("changes, field", [
    ({"speed_kmh": 151.0}, "speed"), ({"speed_kmh": 4.9}, "speed"), ({"speed_kmh": math.nan}, "speed"),
    ({"speed_kmh": math.inf}, "speed"), ({"speed_kmh": "80"}, "speed"), ({"road": "F"}, "roughness"),
    ({"spans": (3.0,)}, "spans"), ({"spans": (15.2,)}, "spans"), ({"spans": (15.0,) * 6}, "spans"),
    ({"spans": ()}, "spans"), ({"vehicle": "bus"}, "vehicle"), ({"seed": -1}, "seed"), ({"seed": 1.5}, "seed"),
    ({"seed": 100_000}, "seed"), ({"bump_height": 0.5}, "bump height"), ({"profile": -2}, "profile"),
    ({"contact": "sticky"}, "tyre contact"),
])
def test_out_of_range_settings_are_rejected_naming_the_field(changes, field):
    with pytest.raises(InputError, match=f"^{field}: "):
        ss.validate(ss.Settings().replace(**changes))


def test_custom_spans_text():
    assert ss.parse_spans("15, 20") == (15.0, 20.0)
    assert ss.parse_spans("12 30") == (12.0, 30.0)
    for bad in ("", "abc", "15, -3", "15, 70", "1e400", "12.5 30"):
        with pytest.raises(InputError, match="^spans: "):
            ss.parse_spans(bad)
    assert ss.bridge_for((15.0, 15.0, 15.0)).name == "continuous-3x15"
    custom = ss.bridge_for((15.0, 20.0))
    assert custom.spans == (15.0, 20.0) and custom.E == ss.bridge_for((15.0,)).E


def test_out_of_range_request_is_never_simulated():
    ready = []
    sim = ss.Simulator(on_ready=lambda run, settings, generation: ready.append(settings))
    with pytest.raises(InputError):
        sim.request(ss.Settings(speed_kmh=1000.0))
    assert sim.runs_started == 0 and sim.generation == 0 and sim._thread is None and ready == []


def test_latest_request_wins_and_no_stale_run_is_shown(monkeypatch):
    """A fast slider drag: the first run is held in progress (an event the test controls) while the
    other values arrive, so the order of events is the same on any machine."""
    delivered = []
    done, entered, release = threading.Event(), threading.Event(), threading.Event()
    simulate = ss.simulate

    def held_simulate(settings):
        if settings.speed_kmh == 60.0:
            entered.set()
            assert release.wait(TIMEOUT_S)
        return simulate(settings)

    monkeypatch.setattr(ss, "simulate", held_simulate)

    def on_ready(run, settings, generation):
        delivered.append((run, settings, generation))
        if settings.speed_kmh == 100.0:
            done.set()

    sim = ss.Simulator(on_ready=on_ready)
    try:
        sim.request(ss.Settings(speed_kmh=60.0, vehicle="5-axle"))
        assert entered.wait(TIMEOUT_S)            # the 60 km/h run is in progress
        assert not sim.idle
        for speed in (70.0, 80.0, 90.0, 100.0):   # the rest of the drag arrives meanwhile
            last = sim.request(ss.Settings(speed_kmh=speed, vehicle="5-axle"))
        release.set()
        assert done.wait(TIMEOUT_S)
        wait_until(lambda: sim.idle, what="the simulator to become idle")
    finally:
        release.set()
        sim.stop()
    assert [s.speed_kmh for _, s, _ in delivered] == [100.0]
    run, settings, generation = delivered[0]
    assert generation == last
    assert sim.runs_started == 2 and sim.runs_discarded == 1    # 60 (superseded, dropped), then 100
    assert run.result.speed == pytest.approx(100.0 * KMH)
    reference = run_scenario(ss.scenario_for(settings))
    np.testing.assert_array_equal(run.result.moments, reference.result.moments)


def test_bump_road_and_profile_index_reach_the_engine():
    bump = ss.scenario_for(ss.Settings(road="bump", bump_height=0.07))
    assert (bump.road.kind, bump.road.height, bump.road.position) == ("bump", 0.07, ss.BUMP_POSITION_M)
    second = ss.simulate(ss.Settings(road="A", seed=4, profile=2))
    reference = run_scenario(ss.scenario_for(ss.Settings(road="A", seed=4)), n_profiles=3)
    np.testing.assert_allclose(second.road.heights[0], reference.road.heights[2])



@pytest.mark.parametrize("road", ["B", "bump"])
def test_cached_model_and_road_give_the_fresh_numbers(road):
    """The explorer reuses model, static envelope and road between runs; a speed change in
    between must not leak a stale road or model into the next run."""
    for speed in (40.0, 90.0, 40.0):
        settings = ss.Settings(road=road, seed=3, speed_kmh=speed, spans=(15.0, 20.0))
        cached = ss.simulate(settings)
        fresh = run_scenario(ss.scenario_for(settings), n_profiles=1, first_profile=settings.profile)
        np.testing.assert_array_equal(cached.road.heights, fresh.road.heights)
        np.testing.assert_array_equal(cached.result.moments, fresh.result.moments)
        assert cached.factors.values == fresh.factors.values

def test_playback_clock():
    clock = ss.Playback(duration=4.0)
    assert clock.advance(1.0) == 1.0
    clock.set_rate(0.5)
    assert clock.advance(1.0) == 1.5
    clock.playing = False
    assert clock.advance(10.0) == 1.5
    clock.playing = True
    clock.set_rate(2.0)
    assert clock.advance(10.0) == 4.0            # held at the end …
    assert clock.advance(0.5) == 4.0
    assert clock.advance(0.6) == 0.0             # … then starts again
    for bad in (0.05, 2.5, math.nan):
        with pytest.raises(InputError, match="^playback rate: "):
            clock.set_rate(bad)
    with pytest.raises(InputError, match="^time: "):
        clock.seek(5.0)
    clock.seek(2.5)
    assert clock.t == 2.5
    clock.start = 1.5                            # the loop starts near the deck, not at t = 0
    clock.seek(0.5)                              # … but seeking may go anywhere
    assert clock.t == 0.5
    assert clock.advance(10.0) == 4.0 and clock.advance(1.1) == 1.5
    clock.seek(3.0)
    clock.restart()
    assert clock.t == 1.5 and clock.playing
    assert ss.step_index(np.arange(0, 1.0, 0.002), 0.5011) == 251


def test_concurrent_requests_leave_the_settings_of_the_latest_request(monkeypatch):
    """GUI callbacks run concurrently (viser's thread pool). Request A is queued first and then held
    until request B, from another thread, has either finished or is waiting for A: A must not
    overwrite B's newer settings, so the session shows what the simulator will run last."""
    from explorer.client_session import ClientSession

    class ObservedLock:
        """A lock that tells when a second thread has to wait for it."""

        def __init__(self):
            self._lock, self.contended = threading.Lock(), threading.Event()

        def __enter__(self):
            if not self._lock.acquire(blocking=False):
                self.contended.set()
                self._lock.acquire()
            return self

        def __exit__(self, *exc):
            self._lock.release()

    queued, real_request = {}, ss.Simulator.request
    session = object.__new__(ClientSession)                          # only what request() uses
    session.settings, session._request_lock = ss.Settings(), ObservedLock()
    session.simulator = ss.Simulator(on_ready=lambda *a: None)
    monkeypatch.setattr(ss.Simulator, "_work", lambda self: None)   # nothing is simulated
    b_done = threading.Event()

    def request_b():
        session.request(speed_kmh=50.0)
        b_done.set()

    def held_request(self, settings):
        generation = real_request(self, settings)
        queued[generation] = settings
        if settings.speed_kmh == 40.0:                               # A, queued: let B run now
            b = threading.Thread(target=request_b)
            b.start()
            wait_until(lambda: b_done.is_set() or session._request_lock.contended.is_set(),
                       what="request B to finish or to wait for A")
            held.append(b)
        return generation

    held: list = []
    monkeypatch.setattr(ss.Simulator, "request", held_request)
    session.request(speed_kmh=40.0)
    held[0].join()
    latest = queued[max(queued)]
    assert latest.speed_kmh == 50.0
    assert session.settings == latest and session.simulator._pending == latest


def test_a_run_past_the_session_budget_is_refused_with_its_estimate():
    """Five 60 m spans at 5 km/h: 148,000 steps of histories (about 3 GiB) would block a lecture hall's
    server; it is refused before anything is built, the same layout at 60 km/h is not."""
    heavy = ss.Settings(spans=(60.0,) * 5, speed_kmh=5.0, vehicle="5-axle")
    with pytest.raises(InputError, match=r"^run: this run would take ≈ .* and ≈ 3\.\d+ GiB, more than a session "
                                         r"may use \(3 min and 2 GiB, in the background\); choose a higher speed "
                                         r"or shorter spans$"):
        ss.validate(heavy)
    sim = ss.Simulator(on_ready=lambda *a: None)
    with pytest.raises(InputError):
        sim.request(heavy)
    assert sim.generation == 0 and sim._thread is None          # nothing queued, nothing started
    ss.validate(heavy.replace(speed_kmh=60.0))
    ss.validate(ss.Settings(speed_kmh=5.0))                       # the default layout at the slowest speed


def test_the_last_callback_to_run_applies_the_controls_latest_value(monkeypatch):
    """Two callbacks of one slider run concurrently: A reads the old value and is held before its
    request; meanwhile the slider moves on and B's callback starts. Whatever order they finish in,
    the session must end on the slider's latest value (each callback reads it under the lock)."""
    from types import SimpleNamespace

    from explorer.client_session import ClientSession
    from explorer.controls import bind

    class ObservedRLock:
        def __init__(self):
            self._lock, self.contended = threading.RLock(), threading.Event()

        def __enter__(self):
            if not self._lock.acquire(blocking=False):
                self.contended.set()
                self._lock.acquire()
            return self

        def __exit__(self, *exc):
            self._lock.release()

    class Slider:
        def __init__(self, value):
            self.value, self.callbacks, self._impl = value, [], SimpleNamespace(uuid="slider")

        def on_update(self, fn):
            self.callbacks.append(fn)
            return fn

    monkeypatch.setattr(ss.Simulator, "_work", lambda self: None)       # nothing is simulated
    session = object.__new__(ClientSession)
    session.settings, session._request_lock = ss.Settings(), ObservedRLock()
    session.simulator = ss.Simulator(on_ready=lambda *a: None)
    session.rejected, session._status_of = [], {}
    slider = Slider(40.0)
    real_request = ClientSession.request
    a_started, b_done = threading.Event(), threading.Event()

    def request(self, **changes):
        if changes.get("speed_kmh") == 40.0 and not a_started.is_set():     # A, with the old value
            a_started.set()
            slider.value = 50.0                                              # the slider moves on ...
            b = threading.Thread(target=lambda: (slider.callbacks[0](SimpleNamespace(client=object())),
                                                 b_done.set()))
            b.start()                                                        # ... and B's callback starts
            wait_until(lambda: b_done.is_set() or self._request_lock.contended.is_set(),
                       what="callback B to finish or to wait for A")
            held.append(b)
        return real_request(self, **changes)

    held: list = []
    monkeypatch.setattr(ClientSession, "request", request)
    bind(session, slider, lambda v: session.request(speed_kmh=v))
    slider.callbacks[0](SimpleNamespace(client=object()))                 # callback A
    held[0].join()
    assert session.settings.speed_kmh == 50.0 == slider.value
    assert session.simulator._pending.speed_kmh == 50.0


def test_a_seek_with_pause_holds_the_clock_where_it_was_put():
    """The time slider's seek pauses in the same step (one lock with the streaming thread's advance, so an
    advance computed from the time before the seek cannot overwrite it), and Play resumes from there."""
    clock = ss.Playback(duration=100.0, rate=1.0)
    clock.advance(3.0)
    clock.seek(42.0, pause=True)
    assert clock.t == 42.0 and not clock.playing and clock.advance(5.0) == 42.0
    assert clock.toggle() is True and clock.advance(1.0) == 43.0
    clock.place(1e9)
    assert clock.t == 100.0
    with pytest.raises(InputError, match="^time: "):
        clock.seek(101.0, pause=True)
    assert clock.t == 100.0 and clock.playing


def test_playback_plays_a_slow_motion_window_once_then_the_users_rate():
    clock = ss.Playback(duration=10.0, t=2.0, rate=1.5)
    clock.slow_down(1.9, 2.5, 0.1)
    assert clock.current_rate == 0.1
    assert clock.advance(1.0) == pytest.approx(2.1)            # 1 wall second at 0.1x
    assert clock.advance(2.0) == pytest.approx(2.3)
    # 3 wall seconds: 2 s to reach the window's end at 0.1x, then 1 s at the user's 1.5x
    assert clock.advance(3.0) == pytest.approx(2.5 + 1.5)
    assert clock.slow is None and clock.current_rate == 1.5 and clock.rate == 1.5
    clock.seek(2.0)                                            # the window is over: the user's rate there now
    assert clock.advance(1.0) == pytest.approx(3.5)
    clock.slow_down(5.0, 6.0, 0.1)
    clock.seek(8.0)                                            # going elsewhere drops a window not reached
    assert clock.slow is None
    clock.slow_down(8.0, 9.0, 0.1)
    clock.toggle()                                             # paused: nothing moves, the window waits
    assert clock.advance(5.0) == 8.0 and clock.slow == (8.0, 9.0, 0.1)
    clock.restart()
    assert clock.slow is None
