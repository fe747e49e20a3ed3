# SPDX-License-Identifier: MIT
"""The README's commands are real: every `make` target it names exists, and
every gesture-daemon / robotctl / swipenav-scenario command line it shows is
accepted by that tool's argument parser (parsed, not run: no camera or CAN
bus is needed)."""

from __future__ import annotations

import re
import shlex
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
README = ROOT / "README.md"


def _code_lines() -> list[str]:
    text = README.read_text()
    lines: list[str] = []
    for lang, block in re.findall(r"```([a-z]*)\n(.*?)```", text, flags=re.S):
        if lang == "text":  # diagrams and sample output
            continue
        joined = re.sub(r"\\\n\s*", " ", block)
        for line in joined.splitlines():
            line = line.split("  #")[0].strip()
            if line:
                lines.append(line)
    return lines


def _commands(prefix: str) -> list[list[str]]:
    out = []
    for line in _code_lines():
        argv = shlex.split(line)
        if argv and Path(argv[0]).name == prefix:
            out.append(argv[1:])
    return out


def test_readme_names_only_existing_make_targets() -> None:
    targets = sorted({argv[0] for argv in _commands("make") if argv})
    assert {"demo", "test", "bench"} <= set(targets)
    for target in targets:
        proc = subprocess.run(["make", "-n", "-s", target], cwd=ROOT, capture_output=True, text=True)
        assert "No rule to make target" not in proc.stderr, f"make {target}: {proc.stderr.strip()}"


@pytest.mark.parametrize("tool", ["gesture-daemon", "robotctl", "swipenav-scenario"])
def test_readme_command_lines_parse(tool: str) -> None:
    commands = _commands(tool)
    if tool != "swipenav-scenario":
        assert commands, f"README shows no {tool} command"
    if tool == "gesture-daemon":
        from swipenav_host.daemon import build_parser
    elif tool == "robotctl":
        from swipenav_host.robotctl import build_parser
    else:
        from swipenav_sim.cli import build_parser
    for argv in commands:
        parser = build_parser()
        if tool == "gesture-daemon" and argv[:1] == ["calibrate"]:
            from swipenav_host.calibrate import build_parser as calibrate_parser
            parser, argv = calibrate_parser(), argv[1:]
        try:
            parser.parse_args(argv)
        except SystemExit as exc:  # argparse's way of rejecting
            pytest.fail(f"README: `{tool} {shlex.join(argv)}` is rejected (exit {exc.code})")
