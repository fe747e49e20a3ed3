# SPDX-License-Identifier: MIT
"""The real-time SIL's command line: bad input is one clear line and exit
status 2, a missing interface is exit status 1 naming it, and a run with a
duration ends by itself with its statistics."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from e2e_support import IFACE, PLANT, SIL_CAN


def run(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([str(SIL_CAN), *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("args, needle", [
    (["--plant", str(PLANT)], "missing --interface"),
    (["--interface", IFACE], "missing --plant"),
    (["--interface", IFACE, "--plant", str(PLANT), "--node", "64"], "--node must be an integer 0..63, got '64'"),
    (["--interface", IFACE, "--plant", str(PLANT), "--speed", "0"], "--speed must be a number 0.01..100, got '0'"),
    (["--interface", IFACE, "--plant", str(PLANT), "--speed", "fast"], "got 'fast'"),
    (["--interface", IFACE, "--plant", str(PLANT), "--duration", "-1"], "--duration must be seconds"),
    (["--interface", IFACE, "--plant", str(PLANT), "--bogus", "1"], "unknown option '--bogus'"),
    (["--interface", IFACE, "--plant", str(PLANT), "--deadline-us", "0"], "--deadline-us must be microseconds"),
    (["--interface", IFACE, "--plant", "/nonexistent/plant.toml"], "/nonexistent/plant.toml"),
])
def test_e2e_sil_can_rejects_bad_arguments_with_one_line_and_status_2(args: list[str], needle: str) -> None:
    r = run(*args)
    assert r.returncode == 2, r
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr


def test_e2e_sil_can_names_a_missing_interface_and_exits_1() -> None:
    r = run("--interface", "nosuchcan9", "--plant", str(PLANT), "--duration", "1")
    assert r.returncode == 1
    assert "no CAN interface 'nosuchcan9'" in r.stderr and "ip link add" in r.stderr


def test_e2e_sil_can_runs_for_its_duration_and_reports_its_ticks(tmp_path: Path) -> None:
    stats = tmp_path / "s.json"
    r = run("--interface", IFACE, "--node", "9", "--plant", str(PLANT), "--speed", "4", "--duration", "0.5",
            "--stats", str(stats))
    assert r.returncode == 0, r.stderr
    s = json.loads(stats.read_text())
    assert s["ticks"] == 500 and s["end"] == "duration" and s["period_ns"] == 250000
    assert s["node"] == 9 and s["interface"] == IFACE and s["deadline_us"] == 1000.0
    # 0.5 s of robot time at 4x is 125 ms of wall time
    assert 0.125 <= s["wall_s"] < 2.0
    assert "missed_deadlines" in r.stderr.splitlines()[-2]  # the exit stats line
    # Status at 10 Hz of robot time: 5 in 0.5 s
    assert s["robot_frames_sent"] >= 5
