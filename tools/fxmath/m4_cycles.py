#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Rough Cortex-M4 cycle estimate from an executed-PC list (one address per
line, as m4_cost.sh extracts from a QEMU trace) and the ELF's disassembly.

Model (ARM Cortex-M4 TRM instruction timings, zero-wait-state memory): 1
cycle per instruction, +1 for LDR*/STR* (single), 1+N for LDM/STM/PUSH/POP,
+2 pipeline refill for a taken branch or any write to the PC, MUL/MLA/
UMULL/SMULL/UMLAL/SMLAL 1. Flash wait states and pipelined back-to-back
loads are ignored, so this is an estimate, not a measurement.

Usage: m4_cycles.py ELF PCLIST [--calls N]   (instructions and cycles per call)
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("elf", help="the ARM ELF that produced the trace")
    ap.add_argument("pclist", help="file with one executed PC (hex) per line")
    ap.add_argument("--calls", type=int, default=1,
                    help="number of calls the PC list covers; the output is per call (default 1)")
    a = ap.parse_args()
    dis = subprocess.run(["arm-none-eabi-objdump", "-d", a.elf], capture_output=True, text=True, check=True).stdout
    ins: dict[int, tuple[int, str, str]] = {}
    for line in dis.splitlines():
        m = re.match(r"^\s*([0-9a-f]+):\s+([0-9a-f]{4})(?: ([0-9a-f]{4}))?\s+(\S+)\s*(.*)$", line)
        if m:
            size = 4 if m.group(3) else 2
            ins[int(m.group(1), 16)] = (size, m.group(4), m.group(5))
    try:
        pcs = [int(x, 16) for x in open(a.pclist).read().split()]
    except (OSError, ValueError) as exc:
        print(f"m4_cycles: cannot read PC list {a.pclist!r}: {exc}", file=sys.stderr)
        return 2
    if a.calls < 1:
        print(f"m4_cycles: --calls {a.calls}: expected an integer >= 1", file=sys.stderr)
        return 2
    cyc = 0
    for i, pc in enumerate(pcs):
        size, op, args = ins.get(pc, (2, "?", ""))
        base = op.split(".")[0]
        c = 1
        if re.match(r"^(ldr|str)(b|h|sb|sh|d|ex)?(eq|ne|cs|cc|mi|pl|hi|ls|ge|lt|gt|le)?$", base):
            c += 1
        elif re.match(r"^(ldm|stm|push|pop)", base):
            c += max(1, args.count(",") + 1)
        nxt = pcs[i + 1] if i + 1 < len(pcs) else pc + size
        if nxt != pc + size and not base.startswith("it"):
            c += 2
        cyc += c
    print(f"{len(pcs) // a.calls} instructions, ~{cyc // a.calls} cycles (estimate)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
