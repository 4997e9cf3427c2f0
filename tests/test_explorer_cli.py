"""`vbi explore` options: bad input is one line naming the field, exit status 2."""

from __future__ import annotations

import pytest

from explorer.cli import build_parser, main


@pytest.mark.parametrize("argv, message", [
    (["explore", "--port", "http"], "vbi: error: port: must be an integer, got 'http'"),
    (["explore", "--port", "70000"], "vbi: error: port: must be in 1..65535, got '70000'"),
])
def test_bad_explore_options(argv, message, capsys):
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err.strip() == message and captured.out == ""


def test_explore_defaults():
    args = build_parser().parse_args(["explore"])
    assert (args.host, args.port, args.output_dir) == ("127.0.0.1", "8080", "./recordings")
