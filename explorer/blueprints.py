"""Default rerun blueprints: how a recording opens in the viewer (declared once per kind).

* :func:`run_blueprint` — a single crossing: the 3D view of beam, axles and road, the
  summary and event log, one time-series panel per reference section (total and static
  moment), contact forces and vehicle DOFs; timeline ``time``.
* :func:`sweep_blueprint` — speed sweeps: per factor the static 2D curve (mean, mean ± std,
  critical speed) and the same on the ``speed`` timeline; the summary table.
"""

from __future__ import annotations

import rerun.blueprint as rrb


def run_blueprint(run) -> rrb.Blueprint:
    """Blueprint of a single-run recording of :class:`~engine.scenario.ScenarioRun` ``run``."""
    length = float(run.model.length)
    eye = rrb.EyeControls3D(position=[0.5 * length, -1.1 * length, 0.35 * length],
                            look_target=[0.5 * length, -2.0, 0.0], eye_up=[0.0, 0.0, 1.0])
    moments = [rrb.TimeSeriesView(origin=f"/moment/{s.name}", name=f"Moment {s.name} ({s.kind}, N·m)")
               for s in run.model.sections]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="/world", name="Beam, axles and road", eye_controls=eye),
                rrb.Tabs(rrb.TextDocumentView(origin="/summary", name="Summary"),
                         rrb.TextLogView(origin="/events", name="Events")),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                *moments,
                rrb.TimeSeriesView(origin="/contact", name="Contact forces (N)"),
                rrb.Horizontal(
                    rrb.TimeSeriesView(origin="/vehicle/displacement", name="Vehicle displacements (m)"),
                    rrb.TimeSeriesView(origin="/vehicle/pitch", name="Vehicle pitch (rad)"),
                ),
            ),
            column_shares=[1, 1],
        ),
        rrb.TimePanel(timeline="time", state="expanded"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


def sweep_blueprint(factor_names: list[str]) -> rrb.Blueprint:
    """Blueprint of a sweep recording with factors ``factor_names``."""
    curves = [rrb.Spatial2DView(origin=f"/curves/{name}", name=f"{name} vs speed (km/h)") for name in factor_names]
    series = [rrb.TimeSeriesView(origin=f"/daf/{name}", name=f"{name} (speed timeline, 0.01 km/h)")
              for name in factor_names]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Tabs(rrb.Grid(*curves, name="DAF curves"), rrb.Grid(*series, name="On the speed timeline")),
            rrb.TextDocumentView(origin="/summary", name="Critical speeds"),
            column_shares=[3, 1],
        ),
        rrb.TimePanel(timeline="speed", state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )
