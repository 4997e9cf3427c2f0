"""The README's Studies section: its Python example runs and prints what the engine computes."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from engine.presets import load_bridge, load_vehicle
from engine.study import sweep_speed

README = Path(__file__).resolve().parent.parent / "README.md"


def studies_section() -> str:
    text = README.read_text()
    return text[text.index("\n## Studies\n"):text.index("\n## ", text.index("\n## Studies\n") + 5)]


def test_studies_example_runs_and_prints_the_critical_speed(capsys):
    blocks = re.findall(r"```python\n(.*?)```", studies_section(), re.S)
    assert len(blocks) == 1
    namespace: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    first_line = capsys.readouterr().out.splitlines()[0]
    result = namespace["result"]
    c = result.critical("HDAF")
    assert first_line == f"HDAF: highest mean {c.mean:.3f} (std {c.std:.3f}) at {c.speed_kmh:g} km/h"
    assert result.speeds_kmh.tolist() == [60.0, 80.0, 100.0] and result.values["HDAF"].shape == (3, 4)
    # the sweep's numbers are those of the work unit at that speed
    unit = sweep_speed(load_bridge("continuous-2x15"), load_vehicle("2-axle"), "B", c.speed_kmh, 4, approach=10.0)
    np.testing.assert_array_equal(unit["HDAF"], result.values["HDAF"][c.index])


def test_studies_section_documents_every_sweep_option():
    from explorer.cli import build_parser

    section = studies_section()
    sweep_parser = build_parser()._subparsers._group_actions[0].choices["sweep"]
    options = [o for a in sweep_parser._actions for o in a.option_strings if o.startswith("--") and o != "--help"]
    missing = [o for o in options if o not in section]
    assert not missing, missing
