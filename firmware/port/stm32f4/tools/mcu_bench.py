#!/usr/bin/env python3
"""make bench step of the STM32F4 port: writes build/bench/mcu.part.json.

- flash_bytes, ram_bytes: of the real image (swipenav.elf): flash = vector
  table + code + constants + .data initialisers; RAM = stack reservation +
  .data + .bss (nothing is allocated at run time).
- worst_stack_bytes: static worst case from the -fstack-usage /
  -fcallgraph-info data (stack_usage.py), main path plus nested interrupts.
- thumb2_instructions_per_planner_tick_32_obstacles,
  thumb2_instructions_per_velocity_tick: the worst robot_tick() of the QEMU
  image's bench phase (32 obstacles loaded, 1000 ticks) in instructions,
  counted by QEMU with -icount shift=0 (one instruction = one virtual ns,
  read from TIM2). QEMU is not cycle accurate: these are instructions, not
  cycles; on the Cortex-M4 with 5 flash wait states behind the ART
  accelerator a cycle count is somewhat higher.
  Targets: 8,400 (5 % of 168 MHz per 1 ms) and 1,700.

usage: mcu_bench.py --elf ELF --obj-dir DIR --qemu-elf ELF [--qemu BIN] --out JSON
Exit status 0, 1 when a measurement failed, 2 on bad usage.
"""
from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fwtools  # noqa: E402
import run_qemu  # noqa: E402
import stack_usage  # noqa: E402

log = logging.getLogger("mcu_bench")

BUDGETS = {
    "flash_bytes": 48 * 1024,
    "ram_bytes": 16 * 1024,
    "thumb2_instructions_per_planner_tick_32_obstacles": 8400,
    "thumb2_instructions_per_velocity_tick": 1700,
}
INSTR_UNIT = "instructions (QEMU -icount)"


def measure(elf: Path, obj_dir: Path, qemu_elf: Path, qemu: str, timeout: float) -> list[dict]:
    flash, ram = fwtools.memory_use(elf)
    stack = stack_usage.analyse(elf, obj_dir, list(stack_usage.DEFAULT_INDIRECT),
                                list(stack_usage.DEFAULT_ISRS))
    run = run_qemu.run_qemu(qemu, qemu_elf, timeout)
    problems = run_qemu.check(run, None)
    if problems:
        raise fwtools.ToolError("QEMU run failed: " + "; ".join(problems))
    b = run.fields("BENCH")
    try:
        if int(b["obstacles"]) != 32:
            raise fwtools.ToolError(f"bench ran with {b['obstacles']} obstacles, expected 32")
        rows = [
            ("flash_bytes", flash, "bytes"),
            ("ram_bytes", ram, "bytes"),
            ("worst_stack_bytes", stack["worst_stack_bytes"], "bytes"),
            ("thumb2_instructions_per_planner_tick_32_obstacles", int(b["planner_max"]), INSTR_UNIT),
            ("thumb2_instructions_per_velocity_tick", int(b["velocity_max"]), INSTR_UNIT),
            ("thumb2_instructions_per_planner_tick_32_obstacles_mean", int(b["planner_mean"]), INSTR_UNIT),
            ("thumb2_instructions_per_velocity_tick_mean", int(b["velocity_mean"]), INSTR_UNIT),
            ("thumb2_instructions_planner_direction_32_obstacles",
             int(run.fields("PROFILE")["planner_direction_32"]), INSTR_UNIT),
            ("qemu_stack_high_water_bytes", int(run.fields("STACK")["high_water_bytes"]), "bytes"),
        ]
    except (KeyError, ValueError) as exc:
        raise fwtools.ToolError(f"unexpected BENCH line {run.lines.get('BENCH')!r}: {exc}") from exc
    return [{"name": n, "value": v, "unit": u} for n, v, u in rows]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--elf", type=Path, required=True, help="real image (make firmware)")
    ap.add_argument("--obj-dir", type=Path, required=True, help="its object directory (.ci files)")
    ap.add_argument("--qemu-elf", type=Path, required=True, help="QEMU image (make firmware-qemu)")
    ap.add_argument("--qemu", default="qemu-system-arm", help="QEMU binary (default qemu-system-arm)")
    ap.add_argument("--timeout", type=float, default=30.0, help="QEMU time limit in seconds (default 30)")
    ap.add_argument("--out", type=Path, required=True, help="where to write the part JSON")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    for p in (args.elf, args.qemu_elf):
        if not p.is_file():
            log.error("no such image: %s (make firmware firmware-qemu)", p)
            return 2
    try:
        rows = measure(args.elf, args.obj_dir, args.qemu_elf, args.qemu, args.timeout)
    except (fwtools.ToolError, stack_usage.StackError) as exc:
        log.error("%s", exc)
        return 1
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(rows, indent=2) + "\n")
    for r in rows:
        budget = BUDGETS.get(r["name"])
        verdict = "" if budget is None else (f"  (budget {budget}: {'ok' if r['value'] <= budget else 'OVER'})")
        log.info("%s = %s %s%s", r["name"], r["value"], r["unit"], verdict)
    return 0


if __name__ == "__main__":
    sys.exit(main())
