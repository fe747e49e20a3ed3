#!/bin/bash
# SPDX-License-Identifier: MIT
# Thumb-2 instruction count of one planner step (planner_direction, 32
# obstacles, + follower_step) on a Cortex-M4 build (-O2 and -Os), executed in
# QEMU (mps2-an386) with one instruction per translation block; the trace
# lines between cost_begin() and cost_end() are the executed instructions.
# Cycles are estimated by tools/fxmath/m4_cycles.py from the M4 instruction
# timings (no flash wait states); the port's DWT cycle counter gives the real
# number.
#
# Usage: tools/fxmath/m4_cost.sh [OUT_DIR]   (default build/fxmath-cost/m4)
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-build/fxmath-cost/m4}
mkdir -p "$out"
for opt in ${M4_OPTS:--O2 -Os}; do
  for mix in 0 1 2; do
    elf="$out/m4_cost$opt.$mix.elf"
    arm-none-eabi-gcc -mthumb -mcpu=cortex-m4 -mfloat-abi=hard -mfpu=fpv4-sp-d16 -std=c99 $opt \
      -DMIX=$mix -DCALLS=4 -ffreestanding -nostdlib -Ifirmware/core/include -Ifirmware/protocol \
      -T tools/fxmath/m4/m4.ld tools/fxmath/m4/m4_cost.c firmware/core/src/planner.c \
      firmware/core/src/follower.c firmware/core/src/fxmath.c -lgcc -o "$elf"
    b=$(arm-none-eabi-nm "$elf" | awk '$3=="cost_begin"{print $1}')
    e=$(arm-none-eabi-nm "$elf" | awk '$3=="cost_end"{print $1}')
    timeout 60 qemu-system-arm -M mps2-an386 -nographic -semihosting -singlestep \
      -d exec,nochain -D "$out/trace.log" -kernel "$elf" >/dev/null 2>&1 || true
    # trace lines: "Trace 0: 0x... [00000000/PC/...]"; keep the PCs executed
    # between cost_begin() and cost_end() (CALLS=4 calls)
    awk -v b="$b" -v e="$e" '
      { if (match($0, /\[[0-9a-f]+\/([0-9a-f]+)\//)) { pc = substr($0, RSTART + 10, 8) } else next }
      pc == b { on = 1; next }
      pc == e && on { on = 0; next }
      on { print pc }' "$out/trace.log" > "$out/pcs.$opt.$mix"
    names=(mixed circles boxes)
    est=$(python3 tools/fxmath/m4_cycles.py "$elf" "$out/pcs.$opt.$mix" --calls 4)
    echo "cortex-m4 $opt ${names[$mix]}: $est per planner step (32 obstacles + follower)"
  done
done
rm -f "$out/trace.log"
