"""The README's Python example runs and its claims about the commands hold."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def test_python_example_runs(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert blocks, "README has no Python example"
    outputs = []
    for code in blocks:  # every block runs; the first is the engine example (the Studies one: test_study_readme.py)
        exec(compile(code, "README.md", "exec"), {})
        outputs.append(capsys.readouterr().out)
    mean, std = (float(v) for v in outputs[0].split())
    assert 0.8 < mean < 1.5 and 0 <= std < 0.5


def test_ci_runs_the_readme_test_command():
    text = README.read_text()
    command = re.search(r"Set up and run the tests:\n\n```sh\n(.*?)\n```", text).group(1)
    ci = (README.parent / ".ci" / "run").read_text()
    assert command in ci.splitlines()
