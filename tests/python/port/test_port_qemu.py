"""The QEMU boot test: the netduinoplus2 build of the image boots, runs the
core on the built-in scenario and prints its result (run_qemu.py)."""
from __future__ import annotations

import subprocess

import pytest

import run_qemu
import stack_usage

QEMU_TIMEOUT_S = 30.0


@pytest.fixture(scope="module")
def qemu_run(images) -> run_qemu.QemuRun:
    return run_qemu.run_qemu("qemu-system-arm", images["qemu"], QEMU_TIMEOUT_S)


@pytest.fixture(scope="module")
def native_lines(images) -> dict[str, str]:
    res = subprocess.run([str(images["native"])], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stdout + res.stderr
    return run_qemu.parse_lines(res.stdout)


def test_port_qemu_image_boots_runs_the_scenario_and_exits_with_pass(qemu_run):
    assert qemu_run.exit_code == 0, qemu_run.output
    assert qemu_run.lines.get("RESULT") == "RESULT PASS", qemu_run.output
    assert run_qemu.check(qemu_run, None) == []
    s = qemu_run.fields("SCENARIO")
    assert s["node"] == "3" and s["state"] == "2"  # goal_reached
    assert abs(float(s["x"]) - 5.0) < 0.05 and abs(float(s["y"])) < 0.05
    assert float(s["min_clear_m"]) > 0.0


def test_port_thumb2_core_computes_bit_for_bit_what_the_native_core_computes(qemu_run, native_lines):
    for tag in ("SCENARIO", "FRAMES"):
        assert qemu_run.lines[tag] == native_lines[tag]
    assert native_lines["RESULT"] == "RESULT PASS"
    assert run_qemu.check(qemu_run, native_lines) == []
    changed = dict(native_lines, SCENARIO=native_lines["SCENARIO"] + " x")
    assert run_qemu.check(qemu_run, changed)  # a difference is noticed


def test_port_qemu_tim2_counts_exactly_one_per_instruction(qemu_run):
    c = qemu_run.fields("CALIB")
    assert int(c["measured"]) == int(c["loop_instructions"]) == 2002


def test_port_tick_cost_is_measured_with_32_obstacles(qemu_run):
    b = {k: int(v) for k, v in qemu_run.fields("BENCH").items()}
    assert b["obstacles"] == 32 and b["ticks"] == 1000
    assert b["planner_ticks"] * b["divider"] == b["ticks"]
    assert b["planner_ticks"] + b["velocity_ticks"] == b["ticks"]
    assert 0 < b["velocity_mean"] <= b["velocity_max"] < b["planner_mean"] <= b["planner_max"]
    # 32 obstacles cost far more than the velocity loop (each is a distance,
    # a unit vector and a 1/d^2 term)
    assert b["planner_mean"] > 3 * b["velocity_mean"]
    # the gradient sum alone is most of the planner tick, and less than all of it
    p = {k: int(v) for k, v in qemu_run.fields("PROFILE").items()}
    assert b["planner_mean"] // 2 < p["planner_direction_32"] < b["planner_max"]
    assert 0 < p["follower_step"] < b["velocity_mean"]


def test_port_measured_stack_stays_under_the_static_worst_case(images, qemu_run):
    res = stack_usage.analyse(images["qemu"], images["qemu"].parent / "obj",
                              ["hal_can_send", "hal_motor", "hal_encoders", "q_wait_tick", "q_counter",
                               "q_motor", "q_print"], ["SysTick_Handler"])
    used = int(qemu_run.fields("STACK")["high_water_bytes"])
    assert 0 < used <= res["worst_stack_bytes"]


def test_port_run_qemu_reports_a_failing_or_hung_guest(tmp_path):
    dead = run_qemu.QemuRun(-1, "", {})
    problems = run_qemu.check(dead, None)
    assert any("exit status" in p for p in problems) and any("RESULT PASS" in p for p in problems)
    assert run_qemu.main(["--elf", str(tmp_path / "missing.elf")]) == 2


def test_port_real_image_survives_missing_clock_and_can_hardware_and_keeps_ticking(images):
    """QEMU models no RCC and no bxCAN: the real image must time out on every
    ready flag instead of hanging, fall back to the HSI, report the CAN
    failure, and run its 1 kHz loop until QEMU is killed."""
    run = run_qemu.run_qemu("qemu-system-arm", images["real"], 4.0)
    assert run.exit_code == -1  # never exits by itself: killed at the time limit
    assert "(PLL timeout, HSI)" in run.output, run.output[:500]
    assert "can1 500000 bit/s BTR 0x011c0001 status -2" in run.output  # 16 MHz: BRP 2, 16 tq, SJW 2
    ticks = [int(line.split()[1]) for line in run.output.replace("\r", "").splitlines()
             if line.startswith("t ")]
    assert len(ticks) >= 2 and ticks[:2] == [1000, 2000]
