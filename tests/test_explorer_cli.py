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
