"""Everything one browser tab owns: its settings, simulator, playback, scene, panel and sweep.

:class:`ClientSession` holds the tab's state and the actions on it; the rest is done elsewhere:

* :mod:`explorer.controls` — the panel's controls wired to the session (GUI callbacks);
* :mod:`explorer.streaming` — the streaming thread, the only writer of the scene;
* :class:`explorer.session.Simulator` and :class:`explorer.sweep_worker.SweepWorker` — the
  re-simulation and the speed sweep, each on its own worker thread, the latest request wins;
* :mod:`explorer.recording_files` — the Save button's recordings (the run on screen, never re-simulated).

Threads: GUI callbacks (viser's pool) only validate and queue work; the workers hand a finished run
to the streaming thread through ``_pending`` (under ``lock``) and :meth:`ClientSession.wake` it: the
server's one :class:`explorer.streaming.Streamer` serves every session in turn, a woken one first.
The underscored attributes are shared with those modules only.
"""

from __future__ import annotations

import threading
import time

from engine.scenario import ScenarioRun
from engine.study import Critical, SweepResult

from . import controls, event_view, streaming
from . import scene as geo
from . import session as ss
from .panels import Panels
from .recording_files import save_shown_run
from .scene_view import SceneView
from .sweep_worker import SweepWorker, sweep_request


class ClientSession:
    """The session of one connected client (``client`` is a ``viser.ClientHandle``)."""

    event_run = None        # the EventRun shown by ``vbi explore --scenario`` (None: single crossings)

    def __init__(self, client, output_dir=None, settings: ss.Settings | None = None, event_run=None,
                 streamer: streaming.Streamer | None = None) -> None:
        """``event_run``: an :class:`engine.traffic.EventRun` to show instead of single crossings (``vbi explore
        --scenario``; :mod:`explorer.event_view`): nothing is re-simulated, the controls the file sets are off.
        ``streamer``: the server's :class:`explorer.streaming.Streamer` (default: one of the session's own)."""
        self.client = client
        self._own_streamer = streamer is None
        self.streamer = streaming.Streamer() if streamer is None else streamer
        self.event_run = event_run
        self.output_dir = output_dir
        self.settings = settings or ss.Settings()
        self.server_settings = self.settings    # the server's --modes and --contact, which the lecture presets restore
        self.lock = threading.RLock()
        self._request_lock = threading.RLock()   # one settings change at a time (:meth:`request`, controls.bind)
        self._readout_lock = threading.Lock()    # the sliders' value lines (controls.bind_readout)
        self.panels = Panels(client.gui, self.settings)
        self.view = SceneView(client.scene) if event_run is None else event_view.EventSceneView(client.scene)
        self.playback = ss.Playback()
        self.frames = ss.FrameCounter()
        self.stream_passes = 0                 # passes of the streaming loop (a heartbeat tests can wait on)
        self.simulator = ss.Simulator(on_ready=self._on_ready, on_error=self._on_error)
        self.sweeper = SweepWorker(on_progress=self._on_sweep_progress, on_done=self._on_sweep_done)
        self.run: ScenarioRun | None = None
        self.run_settings: ss.Settings | None = None
        self.shown: list[ss.Settings] = []     # settings of every run swapped in, in order
        self.speed_curves: dict[str, dict[float, float]] = {}   # Speed curve: series → speed → main factor
        self.rejected: list[str] = []          # messages of rejected control values
        self.sweep: SweepResult | None = None
        self.sweep_settings: ss.Settings | None = None   # the settings self.sweep swept
        self._events: dict[str, dict] = {}      # the run's losses of contact, by dropdown label
        self.last_pose: geo.TruckPose | None = None
        self._pending: tuple | None = None      # (run, settings) finished, waiting for the streaming thread
        self._closed = False
        self._scale_dirty = False               # a new vertical scale (_new_scale) waits for the streaming thread
        self._compare_wanted = None             # (on, (run, settings) kept or None) waits for the streaming thread
        self._plots_dirty = False               # the history plots wait to be rebuilt (a new x axis)
        self._aspect_dirty = False              # ... to get a new height (Taller plots)
        self.ghost = None                       # compare mode's GhostBeam (explorer.compare), streaming thread only
        self.road_scale_chosen = False          # the user set the road exaggeration (for this roughness class)
        self.save_button, self.saved_text = controls.add_recording_folder(client.gui, self.panels, output_dir)
        self.saved: list = []                  # paths of the recordings this session saved
        self._status_of: dict = {}              # control uuid → the message line of its folder
        controls.guard_value_types(self)
        controls.wire(self)
        if event_run is None:
            self.request()
        else:
            event_view.lock_controls(self.panels, event_run)
            for handle in (self.panels.speed_typed, self.panels.speed_set, self.panels.bump_typed, self.panels.bump_set):
                handle.visible = False          # the scenario file sets the speed and the road
            self._pending = (event_run, None)
        self.streamer.add(self)

    # -- public -----------------------------------------------------------------
    def current_run(self) -> ScenarioRun | None:
        """The :class:`ScenarioRun` shown now (``None`` before the first run is ready)."""
        return self.run

    def save_recording(self):
        """Write the run on screen to a new ``.rrd`` in the output folder; returns its path.

        The file name is made from the scenario (bridge, vehicle, road, speed, profile) and the time
        (:func:`explorer.recording_files.recording_path`), never chosen by the browser; an existing
        file is never overwritten.
        """
        if self.event_run is not None:
            path = event_view.save_recording(self.output_dir, self.event_run)
        else:
            path = save_shown_run(self.output_dir, self.run, self.run_settings)
        self.saved.append(path)
        return path

    def request(self, **changes) -> int:
        """Queue a re-simulation with ``changes`` to the settings; raises :class:`InputError` if out of range.

        Serialised: GUI callbacks run concurrently on viser's thread pool, and the settings shown must
        always be those of the simulator's latest request (the last value accepted).
        """
        if self.event_run is not None:
            event_view.refuse(", ".join(changes) or "run")
        with self._request_lock:
            new = self.settings.replace(**changes)
            if new == self.settings and self.simulator.generation > 0:
                return self.simulator.generation      # nothing changed: no new run
            generation = self.simulator.request(new)   # validates first
            self.settings = new
            self.requested_at = time.perf_counter()    # the panel says "Computing…" from then on
            return generation

    def cancel_background(self) -> bool:
        """Stop the run computed in the background (Cancel): its child process is killed, the run shown
        stays, and the settings in force — shown in the controls — are those of the run shown again
        (unless a newer request is queued). False when no background run was in progress."""
        with self._request_lock:
            cancelled = self.simulator.cancel_background()
            if cancelled is None:
                return False
            if self.settings == cancelled and self.run_settings is not None:
                self.settings = self.run_settings
                self.sync_controls(self.run_settings)
            self.panels.status.content = (f"**Cancelled**: the run at {cancelled.speed_kmh:g} km/h was stopped; "
                                          "the run shown stays")
            return True

    def settled(self) -> bool:
        """True when no re-simulation is queued or running and no finished run waits to be swapped in."""
        idle = self.simulator.idle        # first: a run handed on before this is already pending below
        with self.lock:
            return idle and self._pending is None

    def reject(self, message: str, status=None) -> None:
        """Show a rejection in ``status``, the message line of the folder of the control that caused it
        (default: the Scenario folder's), and keep its message in :attr:`rejected`."""
        message = controls.shorten(message)
        self.rejected.append(message)
        (status or self.panels.status).content = f"**Rejected**: {message}"

    def wake(self) -> None:
        """Have the streaming thread serve this session next (a finished run, a new scale, a plot change)."""
        self.streamer.wake(self)

    def close(self) -> None:
        """Stop the session's work: its simulator and sweep, and its stream (returns after a pass of it in
        progress, if any: nothing writes to its scene afterwards)."""
        self._closed = True
        self.sweeper.stop()
        self.simulator.stop()
        self.streamer.remove(self)
        if self._own_streamer:
            self.streamer.stop()

    # -- sweep ------------------------------------------------------------------
    def start_sweep(self, v_from, v_to, v_step, n_profiles) -> None:
        """Start a speed sweep of the current configuration from ``v_from`` to ``v_to`` by ``v_step``
        (km/h) with ``n_profiles`` profiles on a worker thread (progress bar updated); raises
        :class:`InputError` for values out of range (:func:`explorer.sweep_worker.sweep_request`)."""
        if self.event_run is not None:
            event_view.refuse("speed sweep")
        speeds, profiles = sweep_request(v_from, v_to, v_step, n_profiles)
        self.panels.sweep_load.disabled = True
        self.sweeper.start(self.settings, speeds, profiles)

    def critical(self) -> tuple[str, Critical]:
        """The factor with the highest mean over the sweep and its :class:`Critical` speed."""
        name = max(self.sweep.factor_names, key=lambda n: self.sweep.critical(n).mean)
        return name, self.sweep.critical(name)

    def load_critical(self) -> int | None:
        """Load the run at the sweep's critical speed (its worst profile); returns the generation."""
        if self.sweep is None:
            return None
        _, crit = self.critical()
        profile = crit.worst_profile if self.sweep_settings.road not in ("bump", "smooth") else 0
        base = self.sweep_settings.replace(speed_kmh=float(crit.speed_kmh), profile=profile)
        generation = self.simulator.request(base)
        self.settings = base
        self.sync_controls(base)
        return generation

    def sync_controls(self, settings: ss.Settings) -> None:
        """Show ``settings`` in the controls (programmatic values: they trigger no re-simulation)."""
        controls.show_settings(self.panels, settings)

    # -- from the worker threads ----------------------------------------------
    def _on_ready(self, run: ScenarioRun, settings: ss.Settings, generation: int) -> None:
        with self.lock:
            self._pending = (run, settings)
        self.wake()      # swap it in now, before the next plain frame of any session

    def _on_error(self, message: str, generation: int) -> None:
        self.reject(message)

    def _on_sweep_progress(self, percent: float) -> None:
        self.panels.sweep_progress.value = percent

    def _on_sweep_done(self, result: SweepResult, settings: ss.Settings, n_profiles: int) -> None:
        """Show the latest sweep's mean factors over speed, each factor's critical speed and the
        critical one, and let Load bring it up."""
        self.sweep = result
        self.sweep_settings = settings
        names = result.factor_names
        crit = self.critical()
        self.panels.show_sweep(result, crit)
        lines = [f"{name}: max mean {result.critical(name).mean:.3f} at {result.critical(name).speed_kmh:g} km/h"
                 for name in names]
        self.panels.sweep_text.content = (f"{len(result.speeds_kmh)} speeds × {n_profiles} profile(s). "
                                          + "; ".join(lines)
                                          + f"\n\n**Critical**: {crit[0]} at {crit[1].speed_kmh:g} km/h"
                                          f" (profile {crit[1].worst_profile})")
        self.panels.sweep_load.disabled = False
