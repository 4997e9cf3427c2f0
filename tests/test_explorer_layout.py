"""The explorer's layout at the size of a lecture-hall laptop (1400 × 900) in a real browser: the plots
in their own panel at the left, the controls at the right, the bridge in the part of the scene between
them — nothing a demo needs below a fold.

Every measurement is taken from the rendered page (element bounding boxes, the scroll containers' own
boxes and scroll offsets) or from the camera the server holds. The tab is this module's own, opened at
1400 × 900 on a fresh session (the shared tab of ``tests/test_explorer_browser.py`` is smaller and its
speed curve grows with the tests before), with the server and browser fixtures of that module.
"""

from __future__ import annotations

import numpy as np
import pytest

import test_explorer_browser as shared
from test_explorer_browser import choose, look_away, open_tab, project, wait_for, wait_run

browser, app = shared.browser, shared.app      # the module-scoped fixtures, one set for this module

VIEWPORT = {"width": 1400, "height": 900}
ROOF_M = 3.5          # above the deck's top: higher than any truck's body

# An element's box, the box of the scroll container it lies in (its nearest ancestor that scrolls) with
# that container's scroll offset, and the window's size; CSS pixels of the page.
_GEOMETRY = """el => {
  const box = r => ({left: r.left, top: r.top, right: r.right, bottom: r.bottom});
  let p = el.parentElement;
  while (p && !['auto', 'scroll'].includes(getComputedStyle(p).overflowY)) p = p.parentElement;
  return {box: box(el.getBoundingClientRect()), scroller: p ? box(p.getBoundingClientRect()) : null,
          scrolled: p ? p.scrollTop : 0, window: {width: innerWidth, height: innerHeight}}; }"""

_PLOT_CANVAS = "xpath=//div[contains(@class, 'uplot')][.//div[contains(@class, 'u-title')][contains(., {title!r})]]//canvas"

_SCENE_CANVAS = """() => { const c = [...document.querySelectorAll('canvas')].filter(c => !c.closest('.uplot'))
  .sort((a, b) => b.width * b.height - a.width * a.height)[0]; const r = c.getBoundingClientRect();
  return {left: r.left, top: r.top, width: r.width, height: r.height}; }"""

_CONTROL_PANEL = """() => { const r = document.querySelector("[data-testid='floating-panel']").getBoundingClientRect();
  return {left: r.left, top: r.top, right: r.right, bottom: r.bottom}; }"""


@pytest.fixture(scope="module")
def lecture_tab(browser, app):
    """A fresh tab at 1400 × 900 (the default scenario), its own browser context."""
    context, page, session = open_tab(browser, app, VIEWPORT)
    yield page, session
    context.close()


def unscrolled_view(page, locator):
    """Where ``locator``'s element is drawn: ``None`` while it is not rendered yet, else its box, whether
    it lies wholly inside the visible part of its scroll container and of the window, and how far that
    container is scrolled."""
    found = locator.evaluate_all(f"els => els.map({_GEOMETRY})")    # every match at one instant (a plot
    if len(found) != 1:                                             # being rebuilt is there twice or not at all)
        return None
    g = found[0]
    b, s, w = g["box"], g["scroller"], g["window"]
    if b["bottom"] - b["top"] < 5 or b["right"] - b["left"] < 5:
        return None                                   # not laid out yet
    inside = (0 <= b["left"] and b["right"] <= w["width"] and 0 <= b["top"] and b["bottom"] <= w["height"]
              and (s is None or (s["left"] - 1 <= b["left"] and b["right"] <= s["right"] + 1
                                 and s["top"] - 1 <= b["top"] and b["bottom"] <= s["bottom"] + 1)))
    return {"box": b, "scroller": s, "inside": inside, "scrolled": g["scrolled"]}


def demo_elements(page, plot_titles):
    """The locators of what a demo uses: the plots' canvases (by their titles) and the controls."""
    plots = {title: page.locator(_PLOT_CANVAS.format(title=title)) for title in plot_titles}
    controls = {"speed slider": page.get_by_role("slider").first,
                **{label: page.get_by_label(label, exact=True)
                   for label in ("Lecture preset", "Roughness", "Span layout", "Tyre contact")},
                "bump slider": page.get_by_role("slider").nth(1)}
    return {**plots, **controls}


def assert_all_in_view(page, elements) -> None:
    """Wait until every element is rendered, then: each lies inside the visible part of its panel and of
    the window, and no panel had to be scrolled (the page was never scrolled by the test)."""
    def rendered():
        views = {name: unscrolled_view(page, loc) for name, loc in elements.items()}
        return views if all(v is not None for v in views.values()) else None

    views = wait_for(rendered, what=f"{', '.join(elements)} drawn in the page")
    outside = {name: v["box"] for name, v in views.items() if not v["inside"]}
    assert not outside, f"below the fold or off the panel: {outside}"
    assert all(v["scrolled"] == 0 for v in views.values()), views


def test_the_speed_curve_the_moment_plots_and_the_demo_controls_are_in_view_without_scrolling(lecture_tab):
    """At 1400 × 900 with the default scenario (continuous-2x15): the speed curve's and the first moment
    histories' canvases (uPlot) and the speed slider, the bump slider, the preset, roughness, layout and
    contact lists lie inside the visible part of their panels, none scrolled."""
    page, session = lecture_tab
    assert page.viewport_size == VIEWPORT
    assert_all_in_view(page, demo_elements(page, ["Factor vs speed", "C1 (sagging", "C2 (sagging"]))
    # the plots are in their own panel, left of the controls: side by side, not one under the other
    plot = unscrolled_view(page, page.locator(_PLOT_CANVAS.format(title="C1 (sagging")))["box"]
    speed = unscrolled_view(page, page.get_by_role("slider").first)["box"]
    assert plot["right"] < speed["left"]


def test_a_simply_supported_span_shows_its_moment_and_contact_plots_and_every_layout_is_framed_between_the_panels(
        lecture_tab):
    """The lift-off demo's layout (one span: one moment plot and the contact plot) has every plot in view
    without scrolling, the speed curve with its second series too; after each layout change the bridge
    — its deck and the space a truck on it takes — is projected, with the camera the server holds, into
    the part of the scene between the Plots panel and the control panel."""
    page, session = lecture_tab
    choose(page, "Span layout", "simply supported 15 m")
    run = wait_run(session, lambda s: s.spans == (15.0,), "the simply supported run")
    wait_for(lambda: session.panels._run is run and len(session.panels.speed_curve_plot.data) == 4,
             what="the plots of the simply supported run and the speed curve's second series")
    # and in the page: the continuous run's other plots gone, the speed curve's legend with the new series
    # (measured before, the old plots would still push the contact plot down)
    gone = [page.locator(_PLOT_CANVAS.format(title=title)) for title in ("C2 (sagging", "B1 (hogging")]
    legend = page.locator("xpath=//div[contains(@class, 'uplot')][.//div[contains(@class, 'u-title')]"
                          "[contains(., 'Factor vs speed')]]//*[contains(@class, 'u-legend')]")
    wait_for(lambda: all(g.count() == 0 for g in gone) and "15 m · 2-axle · B: DAF" in " ".join(legend.all_inner_texts()),
             what="the simply supported run's plots and speed-curve series drawn in the page")
    assert_all_in_view(page, demo_elements(page, ["Factor vs speed", "C1 (sagging", "Contact force per axle"]))
    assert_framed_between_the_panels(page, session, run)
    choose(page, "Span layout", "3×15 m")
    run = wait_run(session, lambda s: s.spans == (15.0, 15.0, 15.0), "the 3x15 m run")
    assert_framed_between_the_panels(page, session, run)


# Every plot of the Plots panel (viser's uPlot frames outside the control panel and the expand window): its
# title, the frame's geometry (_GEOMETRY), its canvas's height and its legend's text
_PANEL_PLOTS = f"""() => [...document.querySelectorAll('.uplot-container')]
  .filter(el => !el.closest("[data-testid='floating-panel'], .mantine-Modal-root"))
  .map(el => ({{title: (el.querySelector('.u-title') || {{}}).textContent || '',
               canvas: el.querySelector('canvas').getBoundingClientRect().height,
               canvas_width: el.querySelector('canvas').getBoundingClientRect().width,
               legend: (el.querySelector('.u-legend') || {{}}).innerText || '', ...({_GEOMETRY})(el)}}))"""


def shown_plots(page, session, run) -> list[dict] | None:
    """The Plots panel's plots as the page draws them once it shows ``run``'s: ``None`` until the run's
    plots are swapped in on the server, the page shows exactly their titles in their order (the previous
    layout's gone), each canvas as tall as the server made it and as wide as its frame, and the speed curve's
    legend with the run's series; then one dict per plot (title, box, scroller, scrolled, canvas size)."""
    from explorer.panels import curve_label

    p = session.panels
    handles = [h for h in (p.speed_curve_plot, *p.moment_plots.values(), p.contact_plot) if h is not None]
    if p._run is not run or p.speed_curve_plot is None or session.run_settings is None:
        return None
    label = curve_label(run, session.run_settings)
    found = page.evaluate(_PANEL_PLOTS)
    if [f["title"] for f in found] != [h.title for h in handles] or label not in found[0]["legend"]:
        return None
    if any(h.height is not None and abs(f["canvas"] - h.height) > 0.5 for f, h in zip(found, handles)):
        return None                     # a height the server set not drawn yet
    if any(f["canvas_width"] < f["box"]["right"] - f["box"]["left"] - 3 for f in found):
        return None                     # a new plot not yet as wide as its frame (its legend wraps at every entry)
    return found


def assert_every_plot_in_view(page, session, run, what: str) -> list[dict]:
    """Wait until the page shows ``run``'s plots, then: every plot's frame (title, canvas, legend) lies inside
    the visible part of the Plots panel and of the window, the panel not scrolled; returns the plots."""
    plots = wait_for(lambda: shown_plots(page, session, run), what=f"the plots of {what} drawn in the page")
    outside = {f["title"]: (f["box"]["top"], f["box"]["bottom"]) for f in plots if not inside(f)}
    assert not outside, (f"{what}: below the fold of the Plots panel ({plots[0]['scroller']}): {outside}; "
                         f"canvases {[f['canvas'] for f in plots]}")
    assert all(f["scrolled"] == 0 for f in plots), [f["scrolled"] for f in plots]
    return plots


def inside(g) -> bool:
    """Whether a _GEOMETRY measurement's box lies inside the window and its scroll container's box (±1 px)."""
    b, s, w = g["box"], g["scroller"], g["window"]
    return (0 <= b["left"] and b["right"] <= w["width"] and 0 <= b["top"] and b["bottom"] <= w["height"]
            and s is not None and s["left"] - 1 <= b["left"] and b["right"] <= s["right"] + 1
            and s["top"] - 1 <= b["top"] and b["bottom"] <= s["bottom"] + 1)


def test_every_plot_of_the_continuous_and_the_three_span_bridge_is_in_the_plots_panel_without_scrolling(lecture_tab):
    """At 1400 × 900, on the paper's continuous bridge (2×15 m: the speed curve, C1, C2, B1 and the contact
    plot) and on 3×15 m (C1, C2, C3, B1, B2 too), every plot — its title, canvas and legend — lies inside the
    visible part of the Plots panel, nothing scrolled: the hogging plots and the contact plot included; the
    canvases share the panel's height, none lower than explorer.panels.MIN_PLOT_PX. Projector mode (larger
    text in the control panel) keeps them so."""
    from explorer.panels import MIN_PLOT_PX, PROJECTOR_WIDTH_PX

    page, session = lecture_tab
    for layout, spans in (("2×15 m", (15.0, 15.0)), ("3×15 m", (15.0, 15.0, 15.0))):
        if session.run_settings.spans != spans:
            choose(page, "Span layout", layout)
        run = wait_run(session, lambda s, spans=spans: s.spans == spans, f"the {layout} run")
        plots = assert_every_plot_in_view(page, session, run, layout)
        names = [f["title"].split(" ")[0] for f in plots[1:]]
        assert names == [s.name for s in run.model.sections] + ["Contact"]
        assert any("hogging" in f["title"] for f in plots)
        assert min(f["canvas"] for f in plots) >= MIN_PLOT_PX, [f["canvas"] for f in plots]
    page.get_by_role("checkbox", name="Projector mode").click()
    try:
        page.wait_for_function(f"() => ({_CONTROL_PANEL})().right - ({_CONTROL_PANEL})().left === {PROJECTOR_WIDTH_PX}")
        assert_every_plot_in_view(page, session, run, "3×15 m in projector mode")
    finally:
        page.get_by_role("checkbox", name="Projector mode").click()
        wait_for(lambda: session.panels.line_scale == 1.0, what="projector mode off")


def test_in_projector_mode_home_view_frames_the_bridge_in_the_narrower_scene(lecture_tab):
    """Projector mode widens the docked control panel to 600 px, which narrows the scene; Home view
    (clicked in the page, after the camera was moved away) frames the bridge between the panels again."""
    from explorer.panels import PROJECTOR_WIDTH_PX

    page, session = lecture_tab
    page.get_by_role("checkbox", name="Projector mode").click()
    page.wait_for_function(f"() => ({_CONTROL_PANEL})().right - ({_CONTROL_PANEL})().left === {PROJECTOR_WIDTH_PX}")
    try:
        # the server has the narrower canvas and has framed it (the home view refitted): a camera message of
        # the resize still in flight would otherwise carry the old home position back over the move below
        assert_framed_between_the_panels(page, session, session.run)
        look_away(session.client.camera, (200.0, 300.0, 50.0), (200.0, 400.0, 0.0))   # looked elsewhere
        wait_for(lambda: not framed_between_the_panels(page, session, session.run)[0], what="the bridge out of view")
        page.get_by_role("button", name="Home view").click()
        assert_framed_between_the_panels(page, session, session.run)
    finally:
        page.get_by_role("checkbox", name="Projector mode").click()


def framed_between_the_panels(page, session, run):
    """Whether the deck and a truck's room above it project between the Plots panel's right edge and the
    control panel's left edge and inside the scene's height; returns (framed, what was measured)."""
    camera = session.client.camera
    canvas = page.evaluate(_SCENE_CANVAS)
    panel = page.evaluate(_CONTROL_PANEL)
    plots = unscrolled_view(page, page.locator(_PLOT_CANVAS.format(title="Factor vs speed")))
    if plots is None or abs(canvas["width"] / canvas["height"] - camera.aspect) > 0.01:
        return False, {"canvas": canvas, "camera": (camera.image_width, camera.image_height)}   # not resized yet
    scale = canvas["width"] / camera.image_width       # the canvas's pixels (device, adaptive) → CSS pixels
    position, target = np.asarray(camera.position), np.asarray(camera.look_at)
    length = run.model.length
    corners = [(x, 0.0, z) for x in (0.0, length) for z in (0.0, ROOF_M)]
    if any((np.asarray(c) - position) @ (target - position) <= 0 for c in corners):
        return False, {"behind the camera": corners}
    pixels = [project(camera, c) for c in corners]
    xs = [canvas["left"] + scale * u for u, _ in pixels]
    ys = [canvas["top"] + scale * v for _, v in pixels]
    left, right = max(plots["box"]["right"], plots["scroller"]["right"]), panel["left"]
    framed = (left < min(xs) and max(xs) < right and canvas["top"] < min(ys) and max(ys) < canvas["top"] + canvas["height"]
              and max(xs) - min(xs) > 0.4 * (right - left))
    return framed, {"x": xs, "y": ys, "between": (left, right), "canvas": canvas}


def assert_framed_between_the_panels(page, session, run) -> None:
    last = [None]

    def framed():
        ok, last[0] = framed_between_the_panels(page, session, run)
        return ok

    try:
        wait_for(framed, what=f"the {run.model.length:g} m bridge framed between the panels")
    except AssertionError as error:
        raise AssertionError(f"{error}; last measured: {last[0]}") from None


def test_the_fitted_height_shares_a_900_px_window_among_the_plots_and_keeps_a_least_height():
    """explorer.panels.fitted_height (no browser): the plots' frames, legend lines, gaps and canvases add up to
    at most the 900 px window; more plots or longer legends give lower canvases, never below MIN_PLOT_PX nor
    above MAX_PLOT_PX; the legends wrap as chromium drew them (the 2-axle contact plot's on two lines, a
    moment plot's on one, the speed curve's with its series)."""
    from explorer import panels as pn

    moment = ("C1 (sagging, x = 7.5 m): moment [kN·m]", ["t [s]", "total", "static", "now"])
    contact = ("Contact force per axle [kN]", ["t [s]", "axle 1", "axle 2", "0 kN", "lift-off", "now"])
    speed = ("Factor vs speed (every run shown)", ["v [km/h]", "15+15 m · 2-axle · B: SDAF1", "this run"])
    assert [pn.legend_lines(p[1]) for p in (moment, contact, speed)] == [1, 2, 1]
    assert pn.legend_lines([*speed[1][:2], "15 m · 2-axle · B: DAF", "15+15+15 m · 2-axle · B: SDAF1", "this run"]) == 3
    heights = {}
    for spans in (1, 2, 3, 4, 5):
        plots = [speed, *[moment] * (2 * spans - 1), contact]
        h = heights[spans] = pn.fitted_height(plots)
        used = (pn.PANEL_HEAD_PX + pn.PANEL_FOOT_PX + (len(plots) - 1) * pn.PLOT_GAP_PX
                + sum(pn.PLOT_FRAME_PX + pn.LEGEND_LINE_PX * pn.legend_lines(labels) + h for _, labels in plots))
        assert pn.MIN_PLOT_PX <= h <= pn.MAX_PLOT_PX
        assert used <= pn.FIT_WINDOW_PX or h == pn.MIN_PLOT_PX
    assert heights[1] > heights[2] > heights[3] > pn.MIN_PLOT_PX == heights[4] == heights[5]
