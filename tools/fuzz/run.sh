#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# tools/fuzz/run.sh - run each libFuzzer harness for SECONDS from a copy of
# its committed seed corpus (tests/fuzz/corpus/NAME; the copy grows, the
# committed files stay as they are), print one line per harness
#   fuzz: NAME execs=N crashes=K
# and exit 1 if any harness found a crash (the reproducer is kept in
# FUZZ_DIR/artifacts, the log in FUZZ_DIR/logs).
#
#   run.sh FUZZ_DIR SECONDS NAME...
#
# FUZZ_SEED=N fixes libFuzzer's random seed (the make-test smoke run uses 1,
# so a finding there can be replayed); unset, each run differs.
set -u -o pipefail
dir=$1
secs=$2
shift 2
root=$(cd "$(dirname "$0")/../.." && pwd)
mkdir -p "$dir/artifacts" "$dir/logs" "$dir/work"
failed=0
for name in "$@"; do
    bin=$dir/bin/fuzz_$name
    work=$dir/work/$name
    log=$dir/logs/$name.log
    rm -rf "$work"
    mkdir -p "$work"
    cp "$root/tests/fuzz/corpus/$name/"* "$work/"
    rm -f "$dir/artifacts/$name-"*
    opts=(-max_total_time="$secs" -print_final_stats=1 -timeout=10 -rss_limit_mb=2048
          -max_len=4096 -artifact_prefix="$dir/artifacts/$name-")
    [ -n "${FUZZ_SEED:-}" ] && opts+=(-seed="$FUZZ_SEED")
    [ -f "$root/tests/fuzz/$name.dict" ] && opts+=(-dict="$root/tests/fuzz/$name.dict")
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 "$bin" "${opts[@]}" "$work" >"$log" 2>&1
    rc=$?
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    crashes=$(find "$dir/artifacts" -maxdepth 1 -name "$name-*" -type f | wc -l)
    if [ "$rc" != 0 ] && [ "$crashes" = 0 ]; then
        crashes=1 # died without writing a reproducer
    fi
    echo "fuzz: $name execs=${execs:-0} crashes=$crashes"
    if [ "$crashes" != 0 ]; then
        failed=1
        echo "fuzz: $name failed (exit $rc), log $log:" >&2
        grep -E -A25 'ERROR: |runtime error|invariant violated|assertion failed' "$log" | head -60 >&2
    fi
done
exit $failed
