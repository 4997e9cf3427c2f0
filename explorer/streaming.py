"""The streaming of the tabs' sessions (:class:`~explorer.client_session.ClientSession`): one thread for every
session of a server (:class:`Streamer`), the only writer of their scenes, each session at most
:data:`FRAME_RATE` frames per second and all of them together within :data:`DUTY` of the wall time.

Each pass of a session (:func:`stream_pass`) swaps in a finished run the simulator handed on (:func:`install`), applies a new vertical
scale, draws the frame of the playback clock's time and, :data:`SLOW_RATE` times a second, moves the
plot markers, the time slider and the clock text. The drawing itself is :class:`~explorer.scene_view.SceneView`'s
and :class:`~explorer.panels.Panels`'; the camera views are :func:`explorer.scene.home_view` and
:func:`follow_camera`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import threading
import time
import traceback

import numpy as np

from engine.limits import format_duration
from engine.scenario import ScenarioRun

from . import compare as cmp
from . import event_view
from . import scene as geo
from . import session as ss
from .panels import MAX_CURVES, ROAD_EXAGGERATION, curve_label, factors_markdown, main_factor, show_road_warning
from .scene_view import shown_road_heights

FRAME_RATE = 40.0        # frames per second streamed to each browser (at most; fewer under load)
DUTY = 0.65              # the share of the time the streaming passes of every session together may take ...
BUSY_DUTY = 0.3          # ... and while a session's run is being simulated (the swap first, fewer frames)
SLOW_RATE = 8.0          # per second: plot markers, time slider, clock text ...
SLOW_EVERY = 5           # ... and at most every 5th pass of the session (under load, fewer with its frames)
FOLLOW_AHEAD_M = 0.0     # the follow camera looks this far ahead of the truck (0: no panel covers the scene)


def run_key(run: ScenarioRun) -> tuple:
    """Runs with the same key share the scene's meshes (only vertices and poses change)."""
    return (run.model.bridge.spans, run.scenario.vehicle.name, run.scenario.approach)


def home_frame(camera) -> dict:
    """The canvas the home view frames: ``{"aspect"}``, ``camera``'s width / height (the whole canvas is
    free: the Plots and control panels are docked beside it); :func:`explorer.scene.home_view`'s default
    until the browser has sent its size."""
    try:
        width, height = float(camera.image_width), float(camera.image_height)
    except AssertionError:            # no camera message from the browser yet
        return {"aspect": geo.HOME_ASPECT}
    return {"aspect": width / height if width > 0 and height > 0 else geo.HOME_ASPECT}


def home_camera(camera, run: ScenarioRun) -> None:
    """Put ``camera`` (a client's) at the home view (:func:`explorer.scene.home_view`): the whole
    bridge from the front and above (an event's: :func:`explorer.event_view.home_view`), for the
    canvas's shape. While the camera stays there, a canvas of another shape (the panels docked, projector
    mode's wider panel, the window resized) is framed again."""
    frame = home_frame(camera)
    if event_view.is_event(run):
        position, look_at = event_view.home_view(run, **frame)
    else:
        position, look_at = geo.home_view(run.model.length, **frame)
    with departed_writes_allowed(camera.client):   # also from the camera's and the Home button's callbacks,
        camera.up_direction = (0.0, 0.0, 1.0)      # which may run as the tab closes
        camera.position = position
        camera.look_at = look_at
    if getattr(camera, "_vbi_home", None) is None:
        camera.on_update(_refit_home)
    camera._vbi_home = {"run": run, "frame": frame, "position": position, "look_at": look_at}


def _refit_home(camera) -> None:
    """The camera's update callback: a canvas of another shape while the camera is still at the home view
    put there → the home view for the new shape."""
    home = getattr(camera, "_vbi_home", None)
    if home is None or home_frame(camera) == home["frame"]:
        return
    at_home = all(np.allclose(np.asarray(now, float), want, rtol=1e-3, atol=1e-3)
                  for now, want in ((camera.position, home["position"]), (camera.look_at, home["look_at"])))
    if at_home:
        home_camera(camera, home["run"])


def follow_camera(camera, pose: geo.TruckPose) -> None:
    """Put ``camera`` beside the truck of ``pose``, looking :data:`FOLLOW_AHEAD_M` (m) ahead of its axles."""
    x = float(pose.wheel_centre[:, 0].mean())
    camera.look_at = (x + FOLLOW_AHEAD_M, 0.0, 0.5)
    camera.position = (x - 3.0, -16.0, 4.5)


def install(session, run: ScenarioRun, settings: ss.Settings) -> None:
    """Swap the finished ``run`` (made with ``settings``) into ``session``'s scene and panel: the
    truck stays where it was on the road, and every new layout is framed whole. An event
    (:class:`engine.traffic.EventRun`) is installed by :func:`explorer.event_view.install`, and framed here."""
    if event_view.is_event(run):
        event_view.install(session, run)
        home_camera(session.client.camera, run)
        return
    old = session.run
    front = None
    if old is not None:
        k = ss.step_index(old.result.time, session.playback.t)
        front = float(old.result.front_position[k])
    heights = shown_road_heights(run)
    scale = session.view.scale
    with session.lock:
        new_class = session.run_settings is None or session.run_settings.road != settings.road
        if new_class:
            session.road_scale_chosen = False
        chosen = session.road_scale_chosen
    if not chosen:     # the class's default: a new class, or a new profile while the user chose none
        road = geo.default_road_scale(heights, settings.road not in ("smooth", "bump"), ROAD_EXAGGERATION[1])
        if road != scale.road:
            scale = dataclasses.replace(scale, road=road)
            session.panels.road_scale.value = road
    session.view.road_heights = heights
    if old is None or run_key(old) != run_key(run):
        session.view.build(run, scale)
    else:
        session.view.run = run
        session.view.set_scale(scale)
    show_road_warning(session)
    if old is None or [s.name for s in old.model.sections] != [s.name for s in run.model.sections] \
            or old.scenario.vehicle.n_axles != run.scenario.vehicle.n_axles:
        session.panels.build_plots(run)
    else:
        session.panels.update_plots(run, session.playback.t)
    res = run.result
    session.playback.duration = float(res.time[-1])
    session.playback.start = session.panels.window_start(run)
    if front is not None:   # keep the truck where it was on the road
        session.playback.place((front - res.front_position[0]) / res.speed)
    else:                   # the first run: from the loop's start
        session.playback.place(session.playback.start)
    session.panels.time.max = round(float(res.time[-1]), 2)
    show_readout(session, run, settings)
    session._events = session.panels.show_events(run)
    session.view.set_events(list(session._events.values()))
    session.panels.status.content = ""
    if old is None or old.model.bridge.spans != run.model.bridge.spans:
        home_camera(session.client.camera, run)
    session.run, session.run_settings = run, settings
    session.shown.append(settings)
    add_to_speed_curve(session, run, settings)
    preset = ss.LECTURE_PRESETS.get(session.panels.preset.value)
    if preset is not None and not ss.is_preset(settings, preset):
        session.panels.preset.value = ss.NO_PRESET     # a control moved away from the preset chosen


def show_readout(session, run: ScenarioRun, settings: ss.Settings) -> None:
    """The readout of ``run`` (made with ``settings``), with compare mode's reference if any."""
    if event_view.is_event(run):
        session.panels.readout.content = event_view.readout_markdown(run)
        return
    random_road = settings.road not in ("smooth", "bump")
    session.panels.readout.content = factors_markdown(run, settings.profile if random_road else None,
                                                      session.panels.reference)


def apply_plot_changes(session, t: float) -> None:
    """Apply what the controls asked of the plots and the ghost beam (streaming thread, inside the
    client's ``atomic``): compare mode on — the run shown kept as the reference, its ghost beam at time
    ``t`` (s) — or off, a new x axis, taller or normal plots."""
    with session.lock:
        wanted, session._compare_wanted = session._compare_wanted, None
        rebuild, session._plots_dirty = session._plots_dirty, False
        resize, session._aspect_dirty = session._aspect_dirty, False
    panels = session.panels
    if wanted is not None:
        on, kept = wanted
        if session.ghost is not None:
            session.ghost.remove()
            session.ghost = None
        panels.reference = cmp.Reference(*kept) if on else None
        if panels.reference is not None:
            session.ghost = cmp.GhostBeam(session.client.scene, panels.reference, session.view.scale)
            session.ghost.frame(t, session.view.scale)
            panels.compare_status.content = (f"**{panels.reference.label}** ({panels.reference.description}): "
                                              "the translucent beam and the dashed series. Uncheck to clear.")
        else:
            panels.compare_status.content = ""
        rebuild = True
    if session.run is None:
        return
    if rebuild:
        panels.build_plots(session.run)
        show_readout(session, session.run, session.run_settings)
    elif resize:
        panels.set_plot_height()


def add_to_speed_curve(session, run: ScenarioRun, settings: ss.Settings) -> None:
    """Add ``run``'s main factor (:func:`explorer.panels.main_factor`) at its speed to its series of
    ``session.speed_curves`` (:func:`explorer.panels.curve_label`; a point at the same speed is
    replaced, the first series made dropped beyond :data:`~explorer.panels.MAX_CURVES`) and plot them."""
    label = curve_label(run, settings)
    speed = float(settings.speed_kmh)
    curves = session.speed_curves
    points = curves.setdefault(label, {})
    points[speed] = float(run.factors.values[main_factor(run)][0])
    curves[label] = points
    while len(curves) > MAX_CURVES:
        curves.pop(next(iter(curves)))
    session.panels.show_speed_curve(curves, (label, speed))


def show_computing(session, now: float) -> None:
    """While a requested run is being computed, say so in the panel with the time (s) it has taken
    since the request (``now`` is :func:`time.perf_counter`'s); a run computed in the background
    (:class:`explorer.background.BackgroundRun`) also shows its progress bar — the time elapsed over its
    estimate — and the Cancel button. A rejection message is never overwritten, and the swap-in clears
    the line."""
    status = session.panels.status
    job = session.simulator.background
    show_background(session.panels, job)
    if not session.simulator.idle:
        if job is not None:
            text = (f"Computing in the background… {job.elapsed:.0f} s of {format_duration(job.estimate_s)} "
                    "estimated (a run past the interactive budget; Cancel stops it, the run shown stays)")
        else:
            text = f"Computing… {now - getattr(session, 'requested_at', now):.1f} s"
        if not status.content or status.content.startswith("Computing"):
            status.content = text
    elif status.content.startswith("Computing"):
        status.content = ""


def show_background(panels, job) -> None:
    """The progress bar (percent of the estimate) and the Cancel button of ``job``, or both hidden (``None``)."""
    visible = job is not None
    if visible:
        value = round(job.progress(), 1)
        if panels.background_progress.value != value:
            panels.background_progress.value = value
    if panels.background_progress.visible != visible:
        panels.background_cancel.visible = visible      # the button first: once the bar shows its state, both do
        panels.background_progress.visible = visible


@dataclasses.dataclass
class StreamState:
    """What the streamer keeps of one session between its passes (the streaming thread's only)."""

    last: float                       # perf_counter of the previous pass (the playback clock advances by the gap)
    next_frame: float                 # when its next plain frame is due
    next_slow: float                  # when the plot markers, time slider and clock text are next due
    shown_key: tuple | None = None    # (run, step, scale) of the frame on screen
    since_slow: int = SLOW_EVERY      # passes since the slow parts were last shown


def stream_pass(session, state: StreamState, now: float) -> bool:
    """One pass of ``session``'s stream at ``now`` (:func:`time.perf_counter`): swap in a finished run
    (:func:`install`), apply a new vertical scale and what the controls asked of the plots, draw the frame of
    the playback clock's time and, :data:`SLOW_RATE` times a second but at most once every
    :data:`SLOW_EVERY` passes, the slow parts (:func:`show_computing`, :func:`_show_clock`: each resends its plots' data).
    Returns False when the session is closed or its client has gone (nothing more to stream)."""
    wall_dt, state.last = now - state.last, now
    try:
        with departed_writes_allowed(session.client):
            _draw(session, state, now, wall_dt)
    except Exception as exc:  # a vanished client ends its stream; anything else is reported
        if session._closed or session.client.client_id not in session.client._viser_server.get_clients():
            return False
        session.panels.status.content = f"**Display error**: {exc}"
    session.stream_passes += 1
    return not session._closed


class Streamer:
    """One thread streams every session of a server, the only writer of their scenes.

    Thirty tabs with a thread each kept thirty threads asking for the interpreter lock at 40 frames/s:
    a simulation and a swap, which need it between their numpy and compiled calls, waited in line
    behind them (swaps of a second in a lecture hall). Here one thread takes the sessions in turn:

    * a session woken by :meth:`wake` (a finished run to swap in, a new scale, a plot change) is served
      before any plain frame of the others, in the order woken;
    * otherwise the session whose frame is most overdue is served (each at most :data:`FRAME_RATE`
      frames/s; under load every session gets an equal share — a lower frame rate, never a backlog);
    * after every pass the thread rests for long enough that its passes use at most ``duty`` of the time
      (the pass's CPU time, i.e. the time it held the interpreter lock, against the pass and the rest
      after it), ``busy_duty`` while a run is simulated on the server's threads: the rest of the lock
      stays free for the simulations, the swaps, viser's sending (it must keep up, or the frames drawn
      are merged in its buffer and never reach the browsers) and the GUI callbacks.

    Measured with 30 in-process websocket clients (README, Explorer): with a thread per tab a swap took
    up to 0.6–1.7 s and each client received one or two updates a second; with this thread every swap
    took at most 37 ms on the same busy machine, and every frame drawn reaches its client; with frames made
    cheaper (:mod:`explorer.scene_writes`) 15–17.6 frames per second reach each of the 30 clients.
    """

    def __init__(self, frame_rate: float = FRAME_RATE, duty: float = DUTY, busy_duty: float = BUSY_DUTY) -> None:
        self.period = 1.0 / frame_rate
        self.duty, self.busy_duty = duty, busy_duty
        self._cond = threading.Condition()
        self._states: dict = {}           # session → StreamState, in the order added
        self._urgent: list = []           # sessions woken, in order
        self._serving = None              # the session of the pass in progress
        self._rest_until = 0.0            # no plain frame before this (perf_counter)
        self._stopped = False
        self._thread: threading.Thread | None = None
        self.passes = 0                   # passes served (all sessions)

    def add(self, session) -> None:
        """Stream ``session`` from now on (its first pass at once)."""
        now = time.perf_counter()
        with self._cond:
            self._states[session] = StreamState(last=now, next_frame=now, next_slow=now)
            self._urgent.append(session)
            if self._thread is None and not self._stopped:
                self._thread = threading.Thread(target=self._run, name="vbi-stream", daemon=True)
                self._thread.start()
            self._cond.notify_all()

    def wake(self, session) -> None:
        """Serve ``session`` before any plain frame of the others (a finished run, a control's change)."""
        with self._cond:
            if session in self._states and session not in self._urgent:
                self._urgent.append(session)
                self._cond.notify_all()

    def remove(self, session) -> None:
        """Stop streaming ``session``; when called from another thread, returns after its pass in progress
        (if any) has ended: nothing writes to its scene any more."""
        with self._cond:
            self._states.pop(session, None)
            if session in self._urgent:
                self._urgent.remove(session)
            if threading.current_thread() is not self._thread:
                while self._serving is session:
                    self._cond.wait()

    def stop(self) -> None:
        """End the thread (after its pass in progress)."""
        with self._cond:
            self._stopped = True
            self._cond.notify_all()
            thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=2.0)

    @property
    def sessions(self) -> list:
        with self._cond:
            return list(self._states)

    def _simulating(self) -> bool:
        """True while a run of any session is being simulated on the server's threads (a background run's
        child process needs none of this process's interpreter lock)."""
        return any(not session.simulator.idle and session.simulator.background is None for session in self.sessions)

    def _next(self):
        """(session, state) to serve now, waiting for it; ``None`` when stopped. Called holding the lock."""
        while not self._stopped:
            while self._urgent:
                session = self._urgent.pop(0)
                if session in self._states:
                    return session, self._states[session]
            now = time.perf_counter()
            if not self._states:
                self._cond.wait()
                continue
            chosen = min(self._states.items(), key=lambda item: item[1].next_frame)
            due = max(chosen[1].next_frame, self._rest_until)
            if due <= now:
                return chosen
            chosen = None             # no reference to a session while waiting (a closed one is freed)
            self._cond.wait(due - now)
        return None

    def _run(self) -> None:
        while True:
            with self._cond:
                chosen = self._next()
                if chosen is None:
                    return
                session, state = chosen
                self._serving = session
            start, cpu = time.perf_counter(), time.thread_time()
            try:
                alive = stream_pass(session, state, start)
            except Exception:         # not even its error could be shown: that session's stream ends, not the others'
                traceback.print_exc()
                alive = False
            end, cost = time.perf_counter(), time.thread_time() - cpu
            duty = self.busy_duty if self._simulating() else self.duty
            with self._cond:
                self._serving = None
                self.passes += 1
                if not alive:
                    self._states.pop(session, None)
                next_frame = state.next_frame + self.period
                state.next_frame = end if next_frame < end - self.period else next_frame   # no catching up in a burst
                self._rest_until = end + cost * (1.0 / duty - 1.0)
                self._cond.notify_all()
            chosen = session = state = None     # nothing of it kept while waiting for the next one



def departed_writes_allowed(client):
    """A scope in which writes to ``client``'s scene after it has gone are expected: viser warns once per departed
    client about a message queued on its closed connection, and a pass racing a tab's closing is no fault
    (the stream ends after it). viser's own scope for such writes (its message buffer's
    ``sanctioned_dead_writes``); no scope where this viser has none."""
    connection = getattr(client, "_websock_connection", None)
    buffer = connection.get_message_buffer() if hasattr(connection, "get_message_buffer") else None
    scope = getattr(buffer, "sanctioned_dead_writes", None)
    return scope() if scope is not None else contextlib.nullcontext()


def _draw(session, state: StreamState, now: float, wall_dt: float) -> None:
    """The work of :func:`stream_pass`."""
    with session.lock:
        pending = session._pending        # stays pending until it is on screen (see settled)
        scale_dirty, session._scale_dirty = session._scale_dirty, False
        plot_changes = session._compare_wanted is not None or session._plots_dirty or session._aspect_dirty
    try:
        if pending is not None or scale_dirty or plot_changes:
            with session.client.atomic():
                if pending is not None:
                    install(session, *pending)
                if scale_dirty:
                    session.view.set_scale(session._new_scale)
                    if session.run is not None:
                        show_road_warning(session)
                if plot_changes:
                    apply_plot_changes(session, session.playback.t)
    finally:
        with session.lock:
            if pending is not None and session._pending is pending:
                session._pending = None
    if session.run is not None:
        t = session.playback.advance(wall_dt)
        k = ss.step_index(session.run.result.time, t)
        key = (id(session.run), k, session.view.scale)
        state.since_slow += 1
        slow = now >= state.next_slow and state.since_slow >= SLOW_EVERY
        if key != state.shown_key or slow or session.panels.follow.value:
            with session.client.atomic():     # one message window for the whole pass
                if key != state.shown_key:
                    session.last_pose = session.view.frame(k)
                    if session.ghost is not None:         # compare mode: the reference at the same time
                        session.ghost.frame(t, session.view.scale)
                    state.shown_key = key
                    session.frames.tick()
                if session.panels.follow.value:    # also while paused: the camera stays on the truck
                    follow_camera(session.client.camera, session.last_pose)
                if slow:
                    state.next_slow, state.since_slow = now + 1.0 / SLOW_RATE, 0
                    show_computing(session, now)
                    _show_clock(session, t, k)


def _show_clock(session, t: float, k: int) -> None:
    """The plot markers, the time slider and the clock text at time ``t`` (s), step ``k``."""
    panels = session.panels
    panels.update_markers(t)
    panels.time.value = round(t, 2)
    slow = session.playback.slow
    motion = f" · **slow motion {slow[2]:g}×** until t = {slow[1]:.2f} s" if slow is not None else ""
    if event_view.is_event(session.run):      # every vehicle's front axle
        fronts = ", ".join(f"{x:.1f}" for x in session.run.result.axle_positions[k, [a.start for a in
                                                                                 session.run.convoy.axle_ranges]])
        where = f"front axles x = {fronts} m"
    else:
        where = f"front axle x = {float(session.run.result.front_position[k]):6.1f} m"
    panels.clock.content = (f"t = {t:5.2f} s of {session.playback.duration:.2f} s · "
                            f"{where} · {session.frames.fps():.0f} fps{motion}")
