"""`vbi explore` options: bad input is one line naming the field, exit status 2."""

from __future__ import annotations

import pytest

from explorer.cli import build_parser, main


@pytest.mark.parametrize("argv, message", [
    (["explore", "--port", "http"], "vbi: error: port: must be an integer, got 'http'"),
    (["explore", "--port", "70000"], "vbi: error: port: must be in 1..65535, got '70000'"),
    (["explore", "--modes", "0"], "vbi: error: modes: must be >= 1, got 0"),
    (["explore", "--modes", "abc"], "vbi: error: modes: must be all, auto or a whole number of modes >= 1, got 'abc'"),
    (["explore", "--contact", "sticky"],
     "vbi: error: contact: unknown model 'sticky' (choose from bilateral, unilateral)"),
])
def test_bad_explore_options(argv, message, capsys):
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err.strip() == message and captured.out == ""


def test_explore_defaults():
    args = build_parser().parse_args(["explore"])
    assert (args.host, args.port, args.output_dir) == ("127.0.0.1", "8080", "./recordings")


def test_explore_unknown_scenario_is_one_line_exit_2_before_the_server_starts():
    """A real `vbi explore --scenario no-such-thing` process: exit 2, one line on stderr, no traceback,
    and no URL printed (the server never started)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(root)}
    done = subprocess.run([sys.executable, "-m", "explorer.cli", "explore", "--scenario", "no-such-thing"],
                          capture_output=True, text=True, env=env, cwd=root, timeout=300)
    assert done.returncode == 2
    assert done.stdout == ""
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr
    assert lines[0].startswith("vbi: error: scenario: unknown preset 'no-such-thing'")


def test_explore_bad_scenario_file_and_options_it_sets(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('bridge = "continuous-2x15"\n[[vehicles]]\npreset = "5-axle"\nspeed_kmh = 80\n'
                   'direction = "sideways"\n')
    assert main(["explore", "--scenario", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "direction" in err and "sideways" in err
    assert main(["explore", "--scenario", "meeting-pair", "--contact", "unilateral"]) == 2
    assert capsys.readouterr().err.strip() == ("vbi: error: contact: --contact does not apply with --scenario "
                                               "(the scenario file sets it)")
