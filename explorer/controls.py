"""The panel's controls wired to one tab's :class:`~explorer.client_session.ClientSession`.

GUI callbacks run concurrently on viser's thread pool: they only check a value and turn it into an
action of the session (a re-simulation request, a playback change, a sweep, a recording); a value
refused is reported in the message line of its control's folder and the control shows the value in
force again. They never draw the scene: the streaming thread (:mod:`explorer.streaming`) does.
"""

from __future__ import annotations

import math
from decimal import Decimal, InvalidOperation

import viser

from engine.errors import InputError
from engine.presets import load_bridge
from engine.validation import parse_number, within

from . import scene as geo
from . import session as ss
from .panels import DECK_EXAGGERATION, EVENTS_PROMPT, ROAD_EXAGGERATION, X_AXES, Panels, rate_value, scale_values
from .streaming import home_camera

SLOW_MOTION_RATE = 0.1   # × : a loss of contact chosen in the list plays at this rate …
SLOW_MOTION_PAD_S = 0.1  # s : … from this long before it starts to this long after it ends
MAX_MESSAGE = 160        # characters of a rejection message shown (a forged 1 MB value is not echoed)


def shorten(text: str, limit: int = MAX_MESSAGE) -> str:
    """``text`` cut to ``limit`` characters (with an ellipsis)."""
    return text if len(text) <= limit else text[: limit - 1] + "…"


def wrong_type(current, value) -> str | None:
    """Why ``value`` cannot replace ``current`` (a control's value), or ``None``: numbers must stay
    numbers (not text, not a bool), text text, a flag a flag, a tuple a list of as many numbers."""
    def number(x) -> bool:
        return isinstance(x, (int, float)) and not isinstance(x, bool)

    shown = shorten(repr(value), 40)
    if isinstance(current, bool):
        return None if isinstance(value, bool) else f"expected true or false, got {shown}"
    if number(current):
        if not number(value):
            return f"expected a number, got {shown}"
        if isinstance(current, int) and not (math.isfinite(value) and value == int(value)):
            return f"expected a whole number, got {shown}"
        return None
    if isinstance(current, str):
        return None if isinstance(value, str) else f"expected text, got {shown}"
    if isinstance(current, tuple):
        ok = isinstance(value, (list, tuple)) and len(value) == len(current) and all(map(number, value))
        return None if ok else f"expected {len(current)} numbers, got {shown}"
    return None


def add_recording_folder(gui, panels: Panels, output_dir) -> tuple:
    """Fill the Recording folder: where recordings go, the Save button (disabled without
    ``output_dir``) and the line that names the file saved; returns ``(button, saved_line)``."""
    with panels.recording:
        gui.add_markdown(f"Recordings are saved to `{output_dir}`." if output_dir else
                         "No output folder configured (start with `--output-dir DIR`).")
        button = gui.add_button("Save rerun recording", icon=viser.Icon.DEVICE_FLOPPY, disabled=output_dir is None,
                                hint="write the run on screen to a .rrd file in the output folder")
        saved_line = gui.add_markdown("")
    return button, saved_line


def guard_value_types(session) -> None:
    """Check the type of every value a client sends before viser casts it to the control's type
    (viser would turn "100" into 100.0 and fail inside its own loop on "abc", None or a list):
    a value of another type is rejected with a message in the panel and the control keeps the
    value in force."""
    from viser import _messages

    gui = session.client.gui
    interface, original = gui._websock_interface, gui._handle_gui_updates

    async def checked(client_id, message) -> None:
        handle = gui._gui_input_handle_from_uuid.get(message.uuid)
        if handle is not None and "value" in message.updates:
            problem = wrong_type(handle._impl.value, message.updates["value"])
            if problem:
                session.reject(f"{handle.label}: {problem}", session._status_of.get(message.uuid))
                return
        await original(client_id, message)

    interface.unregister_handler(_messages.GuiUpdateMessage, original)
    interface.register_handler(_messages.GuiUpdateMessage, checked)


def bind(session, handle, apply, status=None) -> None:
    """Register ``apply(value)`` for a control of ``session``; programmatic assignments (no client) are
    not applied.

    A value ``apply`` rejects is reported in ``status`` (its folder's message line; default the
    Scenario folder's) and the control is set back to the value in force (the last one accepted or
    assigned), so the field, the slider and the run agree."""
    in_force = [handle.value]
    session._status_of[handle._impl.uuid] = status

    @handle.on_update
    def _(event) -> None:
        if event.client is None:
            in_force[0] = handle.value
            return
        # the value is read inside the lock: callbacks run concurrently, and the last one to get the
        # lock must apply the control's latest value, not the one it saw when it started
        with session._request_lock:
            try:
                apply(handle.value)
                in_force[0] = handle.value
            except InputError as exc:
                session.reject(str(exc), status)
                handle.value = in_force[0]


def typed_number(field: str, text: str, low: float | None = None, high: float | None = None, unit: str = "",
                 whole: bool = False) -> float | int:
    """A number typed as ``text`` (any form Python reads: ``87.5``, ``0.5e2``), in ``[low, high]`` ``unit``
    when they are given; with ``whole`` an exact whole number (``0.5e2`` is 50, ``1.5`` is refused), returned
    as an int. :class:`InputError` naming ``field`` and the text as typed otherwise."""
    typed = shorten(str(text).strip(), 40)
    value = parse_number(field, shorten(str(text), 40))
    if whole:
        try:
            exact = Decimal(str(text).strip())      # exact: 50.0000000000000001 is not 50, as float() would say
        except InvalidOperation:
            exact = Decimal(value)
        if exact != exact.to_integral_value():
            raise InputError(f"{field}: must be a whole number, got {typed}")
        value = int(exact)
    if low is not None and not low <= value <= high:
        raise InputError(f"{field}: must be in [{low:g}, {high:g}]{' ' + unit if unit else ''}, got {typed}")
    return value


def typed_sweep(v_from: str, v_to: str, v_step: str, n_profiles: str) -> tuple:
    """The Speed sweep fields' texts as numbers (``typed_number``: Python's number syntax, the profile count
    a whole number); their ranges are :func:`explorer.sweep_worker.sweep_request`'s, the same rules and
    messages as ``vbi sweep``."""
    return (typed_number("sweep from", v_from), typed_number("sweep to", v_to), typed_number("sweep step", v_step),
            typed_number("profiles", n_profiles, whole=True))


def shown_number(value: float) -> str:
    """A number as a typed field shows it: ``80``, ``86.4``."""
    return f"{float(value):g}"


def bind_typed(session, handle, button, parse, apply, status=None) -> None:
    """A text field (or a tuple of them) whose number is read on the server when ``button`` is clicked (the
    browser sends every key, so only the click says the number is complete): ``apply(parse(*texts))`` acts on
    it, and a text that ``parse`` or ``apply`` refuses is reported in ``status`` and every field set back to
    the value in force — what runs is what was typed, or nothing. Programmatic values are in force."""
    fields = handle if isinstance(handle, tuple) else (handle,)
    in_force = {field._impl.uuid: field.value for field in fields}

    def follow(field) -> None:
        session._status_of[field._impl.uuid] = status

        @field.on_update
        def _(event) -> None:
            if event.client is None:
                in_force[field._impl.uuid] = field.value

    for field in fields:
        follow(field)

    @button.on_click
    def _(event) -> None:
        with session._request_lock:
            texts = [field.value for field in fields]
            try:
                apply(parse(*texts))
                in_force.update({field._impl.uuid: field.value for field in fields})
            except InputError as exc:
                session.reject(str(exc), status)
                for field in fields:
                    field.value = in_force[field._impl.uuid]
            for field in fields:
                resend(field)


def resend(handle) -> None:
    """Send ``handle``'s value to the browser even when the server holds it already: viser's client sends
    one GUI update per 50 ms, so a key typed just before the click may never have arrived, and the field
    must show what the server read (an assignment of an equal value is not sent)."""
    from viser import _messages

    handle._impl.gui_api._websock_interface.queue_message(
        _messages.GuiUpdateMessage(handle._impl.uuid, {"value": handle.value}))


def bind_readout(session, handle, line, text) -> None:
    """Show ``text(value)`` of ``handle`` (a slider whose number box is hidden) in the markdown ``line``,
    whoever sets it; read and written under a lock, so the last update's value is the one shown."""
    lock = session._readout_lock

    @handle.on_update
    def _(event) -> None:
        with lock:
            shown = text(handle.value)
            if line.content != shown:
                line.content = shown


def _speed(session, v: float, typed: bool = False) -> None:
    """A new speed (km/h) from the slider or (``typed``) the typed field: re-simulate, and show it in the
    other one. The slider is never written back from its own callback: a newer value may have arrived."""
    session.request(speed_kmh=v)
    if typed:
        session.panels.speed.value = float(v)
    session.panels.speed_typed.value = shown_number(v)


def _bump(session, cm: float, typed: bool = False) -> None:
    """A new bump height (cm) from the slider or (``typed``) the typed field: re-simulate, and show it in
    the other one (the slider never from its own callback)."""
    session.request(bump_height=cm / 100.0)
    if typed:
        session.panels.bump.value = float(cm)
    session.panels.bump_typed.value = shown_number(cm)


def _seed(session, seed: int) -> None:
    """A new profile seed typed: re-simulate its first profile, and show the seed as a whole number."""
    session.request(seed=seed, profile=0)
    session.panels.seed.value = str(seed)


def wire(session) -> None:
    """Connect every control of ``session``'s panel to its action."""
    p = session.panels
    bind(session, p.preset, lambda v: choose_preset(session, v))
    bind(session, p.projector, lambda v: p.set_projector(bool(v)))
    bind(session, p.speed, lambda v: _speed(session, v))
    bind_typed(session, p.speed_typed, p.speed_set, lambda text: typed_number("speed", text, *ss.SPEED_KMH, "km/h"),
               lambda v: _speed(session, v, typed=True))
    bind(session, p.road, lambda v: session.request(road=v))
    bind(session, p.bump, lambda v: _bump(session, v))
    bind_typed(session, p.bump_typed, p.bump_set, lambda text: typed_number(
        "bump height", text, ss.BUMP_HEIGHT_M[0] * 100, ss.BUMP_HEIGHT_M[1] * 100, "cm"),
               lambda v: _bump(session, v, typed=True))
    bind(session, p.layout, lambda v: _layout(session, v, p.spans.value))
    bind(session, p.spans, lambda v: _layout(session, p.layout.value, v) if p.layout.value == "custom" else None)
    bind(session, p.vehicle, lambda v: session.request(vehicle=v))
    bind(session, p.contact, lambda v: session.request(contact=v))
    bind_typed(session, p.seed, p.seed_set, lambda text: typed_number("profile seed", text, *ss.SEED, whole=True),
               lambda seed: _seed(session, seed))
    bind(session, p.deck_scale, lambda v: _set_scale(session, deck=v), p.view_status)
    bind(session, p.road_scale, lambda v: _set_scale(session, road=v), p.view_status)
    bind(session, p.rate, session.playback.set_rate, p.playback_status)
    bind(session, p.time, lambda t: _scrub(session, t), p.playback_status)
    for handle in (p.deck_scale, p.road_scale):
        bind_readout(session, handle, p.scale_line, lambda _: scale_values(p.deck_scale.value, p.road_scale.value))
    bind_readout(session, p.rate, p.rate_line, rate_value)
    bind(session, p.compare, lambda on: set_compare(session, on), p.compare_status)
    bind(session, p.x_axis, lambda v: _replot(session, x_axis=v), p.plots_status)
    bind(session, p.tall_plots, lambda v: _replot(session, tall=v), p.plots_status)

    @p.new_profile.on_click
    def _(event) -> None:
        seed = (session.settings.seed + 1) % (ss.SEED[1] + 1)
        session.request(seed=seed, profile=0)
        p.seed.value = str(seed)

    @p.show_approach.on_update
    def _(event) -> None:               # the plots' window and the playback loop's start
        if session.run is not None:
            session.playback.start = p.window_start(session.run)
            p.update_plots(session.run, session.playback.t)

    @p.events.on_update
    def _(event) -> None:               # go to a loss of contact, paused at its first step
        chosen = session._events.get(p.events.value)
        if event.client is not None and chosen is not None:
            _scrub(session, chosen["t_start"])
            # Play then shows the flight in slow motion, and the user's rate after it
            session.playback.slow_down(chosen["t_start"] - SLOW_MOTION_PAD_S, chosen["t_end"] + SLOW_MOTION_PAD_S,
                                       SLOW_MOTION_RATE)
            p.events.value = EVENTS_PROMPT   # so that the same flight can be chosen again (a programmatic value: no event)

    @p.home.on_click
    def _(event) -> None:
        p.follow.value = False           # the home view stays where it is put
        if session.run is not None:
            home_camera(session.client.camera, session.run)

    @p.play.on_click
    def _(event) -> None:
        _show_playing(p, session.playback.toggle())

    @p.restart.on_click
    def _(event) -> None:
        session.playback.restart()
        _show_playing(p, True)

    _wire_sweep_and_recording(session)

    @p.background_cancel.on_click
    def _(event) -> None:               # stop the run computed in the background
        session.cancel_background()


def _wire_sweep_and_recording(session) -> None:
    """The Speed sweep folder's Run and Load buttons and the Recording folder's Save button."""
    p = session.panels

    fields = (p.sweep_from, p.sweep_to, p.sweep_step, p.sweep_profiles)

    def start(values) -> None:            # then the fields show the numbers the sweep runs with
        session.start_sweep(*values)
        for field, value in zip(fields, values):
            field.value = shown_number(value) if isinstance(value, float) else str(value)

    bind_typed(session, fields, p.sweep_run, typed_sweep, start, p.sweep_status)

    @p.sweep_load.on_click
    def _(event) -> None:
        session.load_critical()

    @session.save_button.on_click
    def _(event) -> None:
        if event.client is None:
            return
        session.save_button.disabled = True
        try:
            path = session.save_recording()
            session.saved_text.content = (f"Saved `{path.name}` — also offered as a download "
                                          "(the button in the notification)")
            # the same bytes to this browser: a notification with a link that saves the file locally
            event.client.send_file_download(path.name, path.read_bytes())
        except InputError as exc:
            session.reject(str(exc), session.saved_text)
        finally:
            session.save_button.disabled = session.output_dir is None


def set_compare(session, on: bool) -> None:
    """Compare mode on (the run shown becomes the reference: ghost beam and dashed series) or off (both
    removed); applied by the streaming thread. :class:`InputError` before the first run is shown."""
    if on and session.run is None:
        raise InputError("compare: no run is shown yet; wait for the first run")
    with session.lock:
        session._compare_wanted = (bool(on), (session.run, session.run_settings) if on else None)
    session.wake()


def _replot(session, x_axis: str | None = None, tall: bool | None = None) -> None:
    """A new x axis (rebuilds the history plots) or plot height (resizes them), by the streaming thread."""
    if x_axis is not None and x_axis not in X_AXES:
        raise InputError(f"x axis: unknown {x_axis!r} (choose from {', '.join(X_AXES)})")
    with session.lock:
        if x_axis is not None:
            session._plots_dirty = True
        if tall is not None:
            session._aspect_dirty = True
    session.wake()


def choose_preset(session, name: str) -> None:
    """Run the Lecture preset ``name`` (:data:`explorer.session.LECTURE_PRESETS`) and show its settings in
    the controls; the blank entry does nothing. The modes and the tyre contact are the server's
    (``--modes``, ``--contact``), whatever the tab chose before: a preset is its case exactly."""
    if name == ss.NO_PRESET:
        return
    if name not in ss.LECTURE_PRESETS:
        raise InputError(f"lecture preset: unknown {name!r}")
    server = session.server_settings
    session.request(modes=server.modes, contact=server.contact, **ss.LECTURE_PRESETS[name])
    show_settings(session.panels, session.settings)


def show_settings(panels: Panels, settings: ss.Settings) -> None:
    """Show ``settings`` in the scenario controls (programmatic values: they trigger no re-simulation)."""
    p = panels
    p.speed.value = float(settings.speed_kmh)
    p.speed_typed.value = shown_number(settings.speed_kmh)
    p.road.value = settings.road
    p.bump.value = settings.bump_height * 100.0
    p.bump_typed.value = shown_number(settings.bump_height * 100.0)
    p.vehicle.value = settings.vehicle
    p.contact.value = settings.contact
    p.seed.value = str(settings.seed)
    layout = next((name for name, preset in ss.LAYOUTS.items()
                   if preset is not None and load_bridge(preset).spans == settings.spans), "custom")
    if layout == "custom":
        p.spans.value = ", ".join(f"{s:g}" for s in settings.spans)
    p.layout.value = layout


def _show_playing(panels: Panels, playing: bool) -> None:
    """The Play button says what pressing it does: Pause while playing, Play while paused."""
    panels.play.label = "Pause" if playing else "Play"
    panels.play.icon = viser.Icon.PLAYER_PAUSE if playing else viser.Icon.PLAYER_PLAY


def _scrub(session, t: float) -> None:
    """The user moved the time slider to ``t`` (s): show that time and pause, so that the clock does
    not move the slider away under the user's hand (Play resumes from there)."""
    session.playback.seek(t, pause=True)
    _show_playing(session.panels, False)


def _layout(session, layout: str, spans_text: str) -> None:
    """Re-simulate with the spans (m) of the preset ``layout``, or of ``spans_text`` for a custom one."""
    if layout not in ss.LAYOUTS:
        raise InputError(f"span layout: unknown {layout!r} (choose from {', '.join(ss.LAYOUTS)})")
    preset = ss.LAYOUTS[layout]
    if preset is None:
        spans = ss.parse_spans(spans_text)
    else:
        spans = load_bridge(preset).spans
    session.request(spans=spans)


def _set_scale(session, deck=None, road=None) -> None:
    """Hand a new vertical exaggeration (×) of the deck's deflection or of the road to the streaming
    thread; raises :class:`InputError` outside the sliders' ranges."""
    scale = session.view.scale
    if deck is not None:
        within("deflection exaggeration", deck, *DECK_EXAGGERATION, "×")
        scale = geo.VerticalScale(deck=float(deck), road=scale.road)
    if road is not None:
        within("road exaggeration", road, *ROAD_EXAGGERATION, "×")
        scale = geo.VerticalScale(deck=scale.deck, road=float(road))
    with session.lock:
        if road is not None:
            session.road_scale_chosen = True     # kept over new profiles until the roughness class changes
        session._new_scale = scale
        session._scale_dirty = True
    session.wake()
