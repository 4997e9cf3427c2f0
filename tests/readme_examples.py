"""The README's examples as data, and the rule that compares what they print with what it shows.

Blocks: every fenced block with its language (``""`` for console transcripts), text and line.
Console transcripts hold ``$ command`` lines, each followed by the output it shows. Python
examples are ``pycon`` blocks (``>>>`` prompts, run with :mod:`doctest`). TOML examples that
name a file on their first line (``# my-bridge.toml``) are written to that file.

Comparison (:func:`output_mismatch`): a shown line ``...`` stands for any number of lines, a shown
line ending in ``...`` for the rest of that line; every other line must be printed exactly,
in order. Round-off-level numbers (``2.6e-10``: exponent ≤ −9) compare as such, since their
digits differ between processors and BLAS builds.
"""

from __future__ import annotations

import doctest
import re
from dataclasses import dataclass
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"
FENCE = re.compile(r"^```(\w*)\n(.*?)^```[ \t]*$", re.M | re.S)
ROUND_OFF = re.compile(r"\b\d(?:\.\d+)?e-(?:0?9|[1-9]\d)\b")


@dataclass(frozen=True)
class Block:
    language: str
    text: str
    line: int                      # of the opening fence, 1-based


@dataclass(frozen=True)
class Command:
    argv: str                      # the command line after "$ "
    shown: list[str]               # the output the README shows for it
    line: int


def blocks(text: str | None = None) -> list[Block]:
    text = README.read_text() if text is None else text
    return [Block(m.group(1), m.group(2), text.count("\n", 0, m.start()) + 1) for m in FENCE.finditer(text)]


def transcripts(all_blocks: list[Block]) -> list[list[Command]]:
    """The console transcripts: blocks without a language whose first line is a ``$`` command."""
    result = []
    for block in all_blocks:
        lines = block.text.rstrip("\n").split("\n")
        if block.language or not lines[0].startswith("$ "):
            continue
        commands: list[Command] = []
        for offset, line in enumerate(lines):
            if line.startswith("$ "):
                commands.append(Command(line[2:], [], block.line + 1 + offset))
            else:
                commands[-1].shown.append(line)
        result.append(commands)
    return result


def shell_lines(block: Block) -> list[tuple[str, int]]:
    """Command lines of an ``sh`` block (comments stripped, ``\\`` continuations joined)."""
    commands, pending, start = [], "", 0
    for offset, raw in enumerate(block.text.split("\n")):
        line = re.sub(r"\s+#.*$", "", raw).rstrip()
        if not pending:
            start = block.line + 1 + offset
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        line = (pending + line).strip()
        pending = ""
        if line and not line.startswith("#"):
            commands.append((line, start))
    return commands


def named_toml(all_blocks: list[Block]) -> dict[str, str]:
    """File name → text of every TOML example whose first line is ``# NAME.toml``."""
    files = {}
    for block in all_blocks:
        first = block.text.split("\n", 1)[0]
        if block.language == "toml" and re.fullmatch(r"# [\w.+-]+\.toml", first):
            files[first[2:]] = block.text
    return files


def _normal(line: str) -> str:
    return ROUND_OFF.sub("(round-off)", line.rstrip())


def _line_matches(shown: str, printed: str) -> bool:
    shown, printed = _normal(shown), _normal(printed)
    if shown.endswith("...") and shown.strip() != "...":
        return printed.startswith(shown[:-3])
    return shown == printed


def _segment_at(segment: list[str], printed: list[str], at: int) -> bool:
    return at + len(segment) <= len(printed) and all(_line_matches(s, p) for s, p in zip(segment, printed[at:]))


def output_mismatch(shown: list[str], printed: list[str]) -> str | None:
    """``None`` if ``printed`` is what ``shown`` shows (see the module docstring), else what differs."""
    def trim(lines):
        lines = [line.rstrip() for line in lines]
        while lines and not lines[-1]:
            lines.pop()
        return lines

    shown, printed = trim(shown), trim(printed)
    segments, current = [], []
    for line in shown:
        if line.strip() == "...":
            segments.append(current)
            current = []
        else:
            current.append(line)
    segments.append(current)
    free_start = bool(shown) and shown[0].strip() == "..."
    free_end = bool(shown) and shown[-1].strip() == "..."
    at = 0
    for i, segment in enumerate(segments):
        last = i == len(segments) - 1
        if not segment:
            continue
        if i == 0 and not free_start:
            if not _segment_at(segment, printed, 0):
                return f"the output does not start with:\n{segment[0]!r}\nit starts with:\n{printed[:1]!r}"
            at = len(segment)
            continue
        if last and not free_end:
            where = len(printed) - len(segment)
            if where < at or not _segment_at(segment, printed, where):
                return "the output does not end with:\n" + "\n".join(segment) + "\nit ends with:\n" + \
                    "\n".join(printed[-len(segment):])
            at = len(printed)
            continue
        found = next((j for j in range(at, len(printed) - len(segment) + 1) if _segment_at(segment, printed, j)), None)
        if found is None:
            return "these lines are not printed (in this order):\n" + "\n".join(segment)
        at = found + len(segment)
    if not free_end and at != len(printed) and segments[-1]:
        return "more lines are printed than shown:\n" + "\n".join(printed[at:])
    return None


def run_pycon(block: Block, globs: dict) -> tuple[int, str]:
    """Run a ``pycon`` block with :mod:`doctest` (``...`` elides as in the transcripts); returns
    (failures, report). ``globs`` keeps the names the block defined."""
    parser = doctest.DocTestParser()
    test = parser.get_doctest(block.text, globs, f"README.md:{block.line}", str(README), block.line)
    report: list[str] = []
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    runner.run(test, out=report.append, clear_globs=False)
    globs.update(test.globs)                 # DocTest ran on a copy
    return runner.failures, "".join(report)
