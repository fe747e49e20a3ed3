#!/bin/bash
# SPDX-License-Identifier: MIT
# Instruction count of planner_direction (32 obstacles) and follower_step per
# call, native build (-O2) under valgrind callgrind. x86-64 instructions are
# only a proxy for Cortex-M4 cycles (the M4 needs ~2-4 instructions per 64-bit
# shift/add, 1 cycle per UMULL/SMULL); the real Thumb-2 number comes from the
# port's cycle counter.
#
# Usage: tools/fxmath/planner_cost.sh [OUT_DIR]   (default build/fxmath-cost)
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-build/fxmath-cost}
mkdir -p "$out"
cc -std=c99 -O2 -g -Ifirmware/core/include -Ifirmware/protocol tools/fxmath/planner_cost.c \
   firmware/core/src/planner.c firmware/core/src/follower.c firmware/core/src/fxmath.c -o "$out/planner_cost"
n=2000
for mix in mixed circles boxes; do
  for fn in planner_direction follower_step; do
    valgrind --tool=callgrind --callgrind-out-file="$out/cg.$mix.$fn" --toggle-collect="$fn" \
      "$out/planner_cost" $n $mix >/dev/null 2>"$out/vg.log"
    ir=$(callgrind_annotate "$out/cg.$mix.$fn" 2>/dev/null | awk '/PROGRAM TOTALS/{gsub(",","",$1); print $1}')
    echo "$mix $fn: $((ir / n)) instructions per call (x86-64, -O2)"
  done
done
