"""The explorer's lecture tools in a real browser: compare mode (ghost beam and reference series), the
sweep's ± std bands and critical-speed mark, taller and expandable plots, and the position x axis.

One browser, one server and one tab for the module, as in ``tests/test_explorer_browser.py`` (whose
fixtures and helpers these tests share); the plots are read from the page itself, through the uPlot
charts viser registers for tests (``window.__viserTestpoints.uplots``).
"""

from __future__ import annotations

import numpy as np
import pytest

from engine.study import sweep as engine_sweep
from explorer import compare as cmp
from explorer import scene as geo
from explorer import session as ss
from explorer.panels import history_start, plot_indices
import test_explorer_browser as shared
from test_explorer_browser import choose, expand_sweep, fill_sweep, readout, scroll_into_view, wait_for, wait_run

browser, app, tab = shared.browser, shared.app, shared.tab      # the module-scoped fixtures, one set for this module

_CHARTS = """() => Object.values((window.__viserTestpoints || {}).uplots || {}).map(tp => ({
    title: (tp.chart.root.querySelector('.u-title') || {}).textContent || '',
    labels: tp.chart.series.map(s => s.label), data: tp.chart.data.map(d => Array.from(d)),
    bands: (tp.chart.bands || []).map(b => b.series), width: tp.chart.width, height: tp.chart.height}))"""


def chart(page, title_part: str, check=lambda c: True):
    """The chart (title, labels, data, bands, width, height) drawn in the page whose title contains
    ``title_part``, once ``check(chart)`` holds for it."""
    def found():
        charts = [c for c in page.evaluate(_CHARTS) if title_part in c["title"]]
        return charts[0] if len(charts) == 1 and check(charts[0]) else None

    return wait_for(found, what=f"the plot {title_part!r} in the page")


def pause(page, session) -> None:
    if session.playback.playing:
        page.get_by_role("button", name="Pause").click()
    wait_for(lambda: not session.playback.playing, what="pause")


def test_compare_mode_shows_the_reference_as_a_ghost_beam_and_a_second_series_in_every_plot(tab):
    """Simply supported as the reference, then the continuous bridge at the same speed: the moment and
    contact plots in the page carry the reference's series (the engine's numbers, at the same times), the
    readout its factors, and the ghost beam deflects as the reference run at the time shown; unchecking
    Compare removes the ghost and the series."""
    page, session = tab
    choose(page, "Span layout", "simply supported 15 m")
    ref = wait_run(session, lambda s: s.spans == (15.0,) and s.speed_kmh == 80.0, "the simply supported run")
    page.get_by_label("Compare").check()
    wait_for(lambda: session.ghost is not None and session.panels.reference.run is ref, what="compare mode on")
    label = "ref: simply-supported-15, 80 km/h"
    assert session.panels.reference.label == label
    chart(page, "C1 (sagging", lambda c: label in c["labels"])        # the reference's own run: its series too
    choose(page, "Span layout", "2×15 m")
    run = wait_run(session, lambda s: s.spans == (15.0, 15.0), "the continuous run")
    # every moment plot: total, static and the reference (dashed) at the same times
    node = int(np.flatnonzero(np.isclose(ref.model.x_nodes, 7.5))[0])     # the simply supported mid-span
    c1 = chart(page, "C1 (sagging", lambda c: len(c["data"]) == 5 and c["data"][0][0] >= run.result.time[0]
               and np.allclose(c["data"][1], run.result.moments[0][np.searchsorted(run.result.time, c["data"][0]),
                                                                  run.model.sections[0].node] / 1e3))
    assert c1["labels"] == ["t [s]", "total", "static", label, "now"]
    shown_t = np.asarray(c1["data"][0])
    np.testing.assert_allclose(c1["data"][3], np.interp(shown_t, ref.result.time, ref.result.moments[0][:, node]) / 1e3,
                               rtol=1e-12, atol=1e-9)
    for section in run.model.sections:       # on the reference's deck (x ≤ 15 m): its series; beyond: a note
        drawn = chart(page, f"{section.name} (")
        assert (label in drawn["labels"]) == (section.x <= ref.model.length)
        assert (cmp.NO_REFERENCE_DECK in drawn["title"]) == (section.x > ref.model.length)
    contact = chart(page, "Contact force per axle", lambda c: "ref axle 1" in c["labels"])
    n = ref.scenario.vehicle.n_axles
    assert [lab for lab in contact["labels"] if lab.startswith("ref axle")] == [f"ref axle {i + 1}" for i in range(n)]
    i = contact["labels"].index("ref axle 1")
    np.testing.assert_allclose(contact["data"][i], np.interp(contact["data"][0], ref.result.time,
                                                            ref.result.contact_forces[0][:, 0]) / 1e3, rtol=1e-12)
    # the readout: the reference's factors after the run's
    wait_for(lambda: "Compared with" in readout(page) and f"DAF {ref.factors.values['DAF'][0]:.3f}" in readout(page),
             what="the reference's factors in the readout")
    # the ghost beam: the reference's deflection at the time shown, the run's own deck beside it
    pause(page, session)
    t = float(np.interp(0.6 * ref.model.length, ref.result.front_position, ref.result.time))
    session.playback.seek(t)
    k_ref = ss.step_index(ref.result.time, t)
    ghost = session.ghost
    wait_for(lambda: ghost.step == k_ref, what="the ghost at the time shown")
    top = ghost.mesh.vertices.reshape(-1, 4, 3)[:, 0, 2]
    np.testing.assert_allclose(top, -geo.ROAD_LAYER + cmp.GHOST_WIDEN_M
                               + session.view.scale.deck * ref.result.deflection[0, k_ref], atol=1e-12)
    assert ref.result.deflection[0, k_ref].min() < -1e-4           # the truck is on it: the ghost sags
    assert ghost.mesh.opacity == cmp.GHOST_OPACITY and ghost.mesh.vertices[:, 0].max() == ref.model.length
    # clearing: the ghost and every reference series go
    page.get_by_label("Compare").uncheck()
    wait_for(lambda: session.ghost is None and session.panels.reference is None, what="compare mode off")
    chart(page, "C1 (sagging", lambda c: c["labels"] == ["t [s]", "total", "static", "now"])
    chart(page, "Contact force per axle", lambda c: not any(lab.startswith("ref") for lab in c["labels"]))
    wait_for(lambda: "Compared with" not in readout(page), what="the readout without the reference")


def test_position_axis_plots_the_histories_over_the_front_axle_position(tab):
    """x axis "front-axle position" in the page: every history plot's x values are the run's front-axle
    positions (m from the bridge's left end) at the plotted steps; "time" brings the times back."""
    page, session = tab
    run = session.run
    idx = plot_indices(len(run.result.time), start=history_start(run, False))
    choose(page, "x axis", "front-axle position")
    c1 = chart(page, "C1 (sagging", lambda c: c["labels"][0] == "front axle x [m]")
    np.testing.assert_array_equal(c1["data"][0], run.result.front_position[idx])
    contact = chart(page, "Contact force per axle", lambda c: c["labels"][0] == "front axle x [m]")
    np.testing.assert_array_equal(contact["data"][0], run.result.front_position[idx])
    assert c1["data"][0][0] < 0.0 < run.model.length < c1["data"][0][-1]       # approach margin, deck, exit
    choose(page, "x axis", "time")
    c1 = chart(page, "C1 (sagging", lambda c: c["labels"][0] == "t [s]")
    np.testing.assert_array_equal(c1["data"][0], run.result.time[idx])


def test_taller_plots_double_the_history_plots_height_and_a_plot_opens_large(tab):
    """"Taller plots" in the page: every history plot is drawn twice as tall as the height the Plots panel
    gives them (explorer.panels.fitted_height) at the same width, and back, the speed curve as it was; a
    plot's corner button (viser's expand) opens it in a large window."""
    page, session = tab
    fitted = session.panels.plot_height()
    # laid out (a chart can be in the page at its height before it has a width: seen once in a full run)
    before = chart(page, "C1 (sagging", lambda c: c["height"] == fitted and c["width"] > 0)
    speed = chart(page, "Factor vs speed", lambda c: c["height"] == fitted and c["width"] > 0)
    page.get_by_label("Taller plots").check()
    after = chart(page, "C1 (sagging", lambda c: c["height"] > 1.5 * before["height"])
    assert after["width"] == before["width"] and after["height"] == 2 * fitted
    contact = chart(page, "Contact force per axle", lambda c: c["height"] == 2 * fitted)
    assert contact["width"] == before["width"]
    assert chart(page, "Factor vs speed")["height"] == speed["height"]
    page.get_by_label("Taller plots").uncheck()
    chart(page, "C1 (sagging", lambda c: c["height"] == before["height"])
    plot = page.locator(".uplot-container", has_text="C1 (sagging")
    scroll_into_view(plot, "the C1 plot")
    plot.hover()
    plot.locator("button").click()
    modal = page.locator(".mantine-Modal-body canvas").first
    modal.wait_for()
    wait_for(lambda: modal.bounding_box()["width"] > 1.5 * before["width"], what="the large plot")
    page.keyboard.press("Escape")
    page.locator(".mantine-Modal-body").wait_for(state="detached")


def test_sweep_plot_draws_mean_and_std_bands_and_marks_the_critical_speed(tab):
    """The sweep plot in the page: for every factor its mean and mean ± std over the profiles (the engine's
    sweep of the same settings), filled between as a band, and a mark at the critical speed: the speed of
    the highest mean, named with its factor and value."""
    page, session = tab
    expand_sweep(page)
    fill_sweep(page, session)
    settings = session.settings
    page.get_by_role("button", name="Run sweep").click()
    wait_for(lambda: session.sweep is not None and session.sweep_settings == settings, what="the sweep")
    sc = ss.scenario_for(settings)
    expected = engine_sweep(sc.bridge, sc.vehicle, settings.road, [60.0, 80.0, 100.0], 3, seed=settings.seed,
                            modes=sc.modes, contact=sc.contact)
    names = expected.factor_names
    drawn = chart(page, "Mean factor vs speed", lambda c: len(c["data"]) == 2 + 3 * len(names))
    np.testing.assert_array_equal(drawn["data"][0], [60.0, 80.0, 100.0])
    for i, name in enumerate(names):
        mean, std = expected.mean(name), expected.std(name)
        assert drawn["labels"][1 + 3 * i: 4 + 3 * i] == [name, f"{name} + σ", f"{name} − σ"]
        np.testing.assert_allclose(drawn["data"][1 + 3 * i], mean, rtol=1e-12)
        np.testing.assert_allclose(drawn["data"][2 + 3 * i], mean + std, rtol=1e-12)
        np.testing.assert_allclose(drawn["data"][3 + 3 * i], mean - std, rtol=1e-12)
        assert std.min() > 0
    assert drawn["bands"] == [[2 + 3 * i, 3 + 3 * i] for i in range(len(names))]
    critical = max(names, key=lambda n: expected.mean(n).max())
    j = int(np.argmax(expected.mean(critical)))
    mark = np.asarray(drawn["data"][-1], float)
    assert np.flatnonzero(np.isfinite(mark)).tolist() == [j]
    assert mark[j] == pytest.approx(expected.mean(critical)[j], rel=1e-12)
    v = expected.speeds_kmh[j]
    assert drawn["labels"][-1] == f"critical: {critical} {expected.mean(critical)[j]:.3f} at {v:g} km/h"


def test_the_reference_is_sampled_at_the_same_time_or_front_axle_position_and_only_on_its_deck():
    """Without a browser: a reference at 80 km/h against a run at 100 km/h — on the time axis its values at
    the run's times, on the position axis at the run's front-axle positions (the same place on the road);
    its moment at a node's x is that node's history, and beyond its deck there is none."""
    settings = ss.Settings(spans=(15.0,), speed_kmh=80.0)
    ref = cmp.Reference(ss.simulate(settings), settings)
    run = ss.simulate(settings.replace(spans=(15.0, 15.0), speed_kmh=100.0))
    idx = plot_indices(len(run.result.time), start=history_start(run, False))
    node = int(np.flatnonzero(np.isclose(ref.run.model.x_nodes, 7.5))[0])
    moment = cmp.reference_moment(ref, 7.5)
    np.testing.assert_array_equal(moment, ref.run.result.moments[0][:, node])
    assert cmp.reference_moment(ref, 22.5) is None and cmp.reference_moment(ref, 15.0) is not None
    by_time = cmp.reference_on(ref, run, idx, False, moment)
    by_place = cmp.reference_on(ref, run, idx, True, moment)
    np.testing.assert_allclose(by_time, np.interp(run.result.time[idx], ref.run.result.time, moment))
    np.testing.assert_allclose(by_place, np.interp(run.result.front_position[idx], ref.run.result.front_position, moment))
    assert not np.allclose(by_time, by_place)              # different speeds: another time, another place
    assert ref.label == "ref: simply-supported-15, 80 km/h"


def test_a_forged_x_axis_is_rejected_next_to_it_and_the_plots_stay(tab):
    """An x axis no option names (what a modified client could send) is rejected with a one-line message
    in the Plot options folder, next to the control; the dropdown shows the axis in force, the plots stay."""
    import asyncio

    from viser import _messages

    page, session = tab
    p = session.panels
    plots = dict(p.moment_plots)
    message = _messages.GuiUpdateMessage(p.x_axis._impl.uuid, {"value": "sideways"})
    gui = session.client.gui
    dispatch = gui._websock_interface._handle_incoming_message(session.client.client_id, message)
    asyncio.run_coroutine_threadsafe(dispatch, gui._event_loop).result(10)
    wait_for(lambda: p.plots_status.content.startswith("**Rejected**: x axis: unknown 'sideways'"),
             what="the rejection in the Plot options folder")
    wait_for(lambda: p.x_axis.value == "time", what="the dropdown set back to the axis in force")   # after the message
    assert "sideways" not in p.status.content and p.moment_plots == plots
    page.get_by_text("x axis: unknown 'sideways'").wait_for()
