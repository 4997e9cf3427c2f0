"""The Python API's bad arguments: one InputError naming the argument (the command line's rule, for notebooks)."""

from __future__ import annotations

import pytest


def test_the_python_api_names_a_bad_argument_instead_of_failing_inside():
    """Natural mistakes in a notebook — a preset's name for a Bridge, a zero speed for the reference solver, a
    zero sampling step — are one InputError naming the argument, not an AttributeError or a division by
    zero somewhere inside."""
    from engine import (Scenario, build_bridge_model, load_bridge, load_vehicle, simulate_dense, smooth_profile,
                        static_envelope)
    from engine.errors import InputError

    bridge, vehicle = load_bridge("simply-supported-15"), load_vehicle("2-axle")
    cases = [
        (lambda: Scenario(bridge="continuous-2x15", vehicle=vehicle, speed=20.0),
         "bridge: expected a Bridge, e.g. load_bridge('continuous-2x15'), got 'continuous-2x15'"),
        (lambda: Scenario(bridge=bridge, vehicle=None, speed=20.0), "vehicle: expected a Vehicle"),
        (lambda: Scenario(bridge=bridge, vehicle=vehicle, speed=20.0, road="A"), "road: expected a RoadSpec"),
        (lambda: simulate_dense(build_bridge_model(bridge), vehicle, 0.0, smooth_profile(-20.0, 40.0)),
         "speed: must be > 0"),
        (lambda: simulate_dense(build_bridge_model(bridge), vehicle, 10.0, smooth_profile(-20.0, 40.0), approach=-5.0),
         "approach: "),
        (lambda: static_envelope(build_bridge_model(bridge), vehicle, step=0.0), "step: must be > 0 m, got 0"),
        (lambda: static_envelope(build_bridge_model(bridge), vehicle, refine_levels=1.5),
         "refine_levels: must be a whole number >= 0, got 1.5"),
    ]
    for call, message in cases:
        with pytest.raises(InputError) as caught:
            call()
        assert str(caught.value).startswith(message), (message, str(caught.value))


def test_lift_off_intervals_names_a_profile_the_run_does_not_have():
    """``lift_off_intervals(result, profile)``: a profile past the run's, a negative one (which numpy would read
    from the end) or a fraction is an error naming ``profile``; a ``lost`` mask of another shape names ``lost``."""
    import numpy as np

    from engine import build_bridge_model, lift_off_intervals, load_bridge, load_vehicle, simulate, smooth_profile
    from engine.errors import InputError

    model = build_bridge_model(load_bridge("simply-supported-15"))
    run = simulate(model, load_vehicle("2-axle"), 20.0, smooth_profile(-30.0, 40.0), approach=5.0)
    assert lift_off_intervals(run, 0) == [[], []]                       # a smooth road: no flight
    for profile in (1, -1, 0.5, True):
        with pytest.raises(InputError, match=r"^profile: must be a whole number 0 \.\. 0 "):
            lift_off_intervals(run, profile)
    with pytest.raises(InputError, match=r"^lost: must have the shape \(n_t, n_axles\)"):
        lift_off_intervals(run, 0, np.zeros((3, 2), dtype=bool))
