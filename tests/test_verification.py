"""`vbi verify`: every case passes on this code, its table and JSON say what was compared, and a
tolerance tightened below a case's real difference makes it fail with exit status 1."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from engine import verification
from explorer.cli import main

KEYS = {"name", "reference", "source", "computed", "relative_difference", "tolerance", "passed"}


def test_every_case_passes_and_states_its_comparison(capsys):
    assert main(["verify", "--json"]) == 0
    cases = json.loads(capsys.readouterr().out)["cases"]
    assert len(cases) == len(verification.CASES) >= 12
    for case in cases:
        assert set(case) == KEYS
        assert case["passed"] is True
        assert case["relative_difference"] == pytest.approx(
            abs(case["computed"] - case["reference"]) / abs(case["reference"]), rel=1e-12)
        assert case["relative_difference"] <= case["tolerance"]
        assert case["computed"] != case["reference"] or "dense" in case["source"]
    names = " | ".join(case["name"] for case in cases)
    sources = " | ".join(case["source"] for case in cases)
    for what in ("f1", "static max", "moving force", "sprung mass", "crawl", "flight time"):
        assert what in names, what
    for what in ("closed form", "Frýba", "DOP853", "dense solver", "influence line", "DAF = 1"):
        assert what in sources, what


def test_a_tolerance_below_the_real_difference_fails_with_exit_1(monkeypatch, capsys):
    checks = {c.name: c for c in verification.run_checks()}
    name = "moving force 280 kN at 40 m/s: peak mid-span moment (N·m)"
    real = checks[name].relative_difference
    assert real > 0
    tightened = [replace(case, tolerance=real / 2) if case.name == name else case for case in verification.CASES]
    monkeypatch.setattr(verification, "CASES", tightened)
    assert main(["verify"]) == 1
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith(name))
    assert " FAIL " in row
    assert sum(" FAIL " in line for line in out.splitlines()) == 1
    assert out.splitlines()[-1] == f"{len(tightened) - 1} of {len(tightened)} cases pass; 1 FAIL"
    assert main(["verify", "--json"]) == 1
    cases = json.loads(capsys.readouterr().out)["cases"]
    assert [c["name"] for c in cases if not c["passed"]] == [name]


def test_a_non_finite_result_is_an_error_not_a_row(monkeypatch, capsys):
    broken = verification.Case("broken", "nowhere", 1e-3, lambda: (1.0, float("nan")))
    monkeypatch.setattr(verification, "CASES", [broken])
    assert main(["verify"]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.strip().splitlines() == [("vbi: error: broken: the result contains NaN or inf "
                                                  "(numerically unstable run)")]
