# SPDX-License-Identifier: MIT
"""swipenav-scenario run end to end: metrics.json from both engines, and bad
input refused by the SIL comes back as exit 2 with the SIL's message."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from swipenav_sim.cli import main as cli_main


def test_run_both_engines_writes_traces_metrics_and_comparison(tmp_path: Path, sil_binary: Path,
                                                               scenario_dir: Path) -> None:
    rc = cli_main(["run", str(scenario_dir / "open_field.toml"), "-o", str(tmp_path), "--engine", "both",
                   "--sil", str(sil_binary), "--plot"])
    assert rc == 0
    doc = json.loads((tmp_path / "metrics.json").read_text())
    assert set(doc["engines"]) == {"sil", "reference"}
    for e in doc["engines"].values():
        assert e["reached_goal"] is True and Path(e["trace"]).is_file()
    assert doc["comparison"]["max_deviation_m"] < 0.01
    assert (tmp_path / "path.png").is_file() and (tmp_path / "tx_sil.log").is_file()


def test_plant_value_the_sil_refuses_exits_2_with_its_message(tmp_path: Path, sil_binary: Path) -> None:
    f = tmp_path / "neg.toml"
    # positive (the scenario check passes) but beyond the SIL's 1..1000 limit
    f.write_text('name = "neg"\nduration_s = 2.0\n[goal]\nx = 1.0\ny = 0.0\n[plant]\nrk4_substeps_per_ms = 5000\n')
    proc = subprocess.run([sys.executable, "-m", "swipenav_sim.cli", "run", str(f), "-o", str(tmp_path / "o"),
                           "--sil", str(sil_binary)], capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr.startswith("swipenav-scenario: SIL refused its input: ")
    assert "rk4_substeps_per_ms" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_every_tool_explains_its_options() -> None:
    for mod in ("swipenav_sim.cli", "swipenav_sim.demo", "swipenav_sim.bench"):
        proc = subprocess.run([sys.executable, "-m", mod, "--help"], capture_output=True, text=True)
        assert proc.returncode == 0 and "usage:" in proc.stdout and "--" in proc.stdout
