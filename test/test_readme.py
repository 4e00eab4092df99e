"""The README's commands exist: every executable, subcommand, flag and make target it shows.

A newcomer copies these lines first; a renamed flag must fail here, not on their machine.
"""

from __future__ import annotations

import argparse
import re
import shlex
from pathlib import Path

import pytest

from closedloop_walking.cli import build_parser

REPO_ROOT = Path(__file__).resolve().parents[1]
README = REPO_ROOT / "README.md"
MAX_README_LINES = 250


def _code_blocks(text: str) -> list[str]:
    """The bodies of the fenced ``bash`` blocks of a Markdown text."""
    return re.findall(r"^```bash\n(.*?)^```", text, flags=re.MULTILINE | re.DOTALL)


def _commands(text: str) -> list[list[str]]:
    """Each command line of the bash blocks as words, comments and continuations joined."""
    commands = []
    for block in _code_blocks(text):
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words:
                commands.append(words)
    return commands


def _console_scripts() -> set[str]:
    setup = (REPO_ROOT / "setup.py").read_text()
    return set(re.findall(r'"([\w-]+) = [\w.]+:main"', setup))


def _make_targets() -> set[str]:
    makefile = (REPO_ROOT / "Makefile").read_text()
    return set(re.findall(r"^([\w-]+):", makefile, flags=re.MULTILINE))


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    raise AssertionError("the closedloop-walking parser has no subcommands")


def _options(parser: argparse.ArgumentParser) -> set[str]:
    return {flag for action in parser._actions for flag in action.option_strings}


def _unknown(words: list[str], scripts, targets, subcommands) -> list[str]:
    """What in one README command does not exist (empty if it all does)."""
    program = words[0]
    if program == "make":
        return [f"make target {t!r}" for t in words[1:] if t not in targets]
    if not program.startswith(".venv/bin/"):
        return []
    name = program.removeprefix(".venv/bin/")
    if name not in scripts:
        return [f"executable {name!r} (not a console script of setup.py)"]
    if name != "closedloop-walking":
        return []
    if len(words) < 2 or words[1] not in subcommands:
        return [f"subcommand {words[1:2]!r}"]
    flags = _options(subcommands[words[1]])
    return [
        f"{words[1]} flag {word.split('=')[0]!r}"
        for word in words[2:]
        if word.startswith("--") and word.split("=")[0] not in flags
    ]


def test_every_command_in_the_readme_exists():
    commands = _commands(README.read_text())
    scripts, targets = _console_scripts(), _make_targets()
    subcommands = _subparsers(build_parser())
    assert len(commands) >= 8, "the README's bash blocks were not found"
    missing = [
        f"{' '.join(words)}: {what}"
        for words in commands
        for what in _unknown(words, scripts, targets, subcommands)
    ]
    assert missing == []


@pytest.mark.parametrize(
    "line, problem",
    [
        (".venv/bin/closedloop-walking simulate --robot jvrc1 --velocity 0.2", "--velocity"),
        (".venv/bin/closedloop-walking walk --robot jvrc1", "walk"),
        (".venv/bin/mpc_nodes --ros-args", "mpc_nodes"),
        ("make tests", "tests"),
    ],
)
def test_a_wrong_command_is_caught(line, problem):
    """The check above can fail: a misspelt flag, subcommand, executable or target is named."""
    text = f"```bash\n{line}\n```\n"
    found = [
        what
        for words in _commands(text)
        for what in _unknown(
            words, _console_scripts(), _make_targets(), _subparsers(build_parser())
        )
    ]
    assert len(found) == 1 and problem in found[0]


def test_the_readme_is_a_reference_of_at_most_250_lines():
    lines = README.read_text().splitlines()
    assert len(lines) <= MAX_README_LINES
    assert any(line.startswith("## Deviations from the paper") for line in lines)
