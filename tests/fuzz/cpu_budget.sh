#!/usr/bin/env bash
# Runs one cargo-fuzz target at nice 19 until its fuzzing process has used
# CPU_SECONDS of CPU (user + sys), then stops it with SIGINT, so libFuzzer
# prints its final stats. A CPU budget, not a wall-clock one: on a shared
# machine wall time says little about how much fuzzing was done.
#
#   tests/fuzz/cpu_budget.sh TARGET CPU_SECONDS [OUT_DIR]
#
# The target's seeds (tests/fuzz/corpus/TARGET) are copied to
# OUT_DIR/corpus (default /tmp/fuzz-TARGET), which the run grows; its
# output goes to OUT_DIR/log and the CPU used so far to OUT_DIR/cpu.
# Crashes land in tests/fuzz/artifacts/TARGET/. Needs nightly and
# cargo-fuzz (tests/fuzz/README.md).
set -u
target=$1
limit=$2
out=${3:-/tmp/fuzz-$target}
cd "$(git -C "$(dirname "$0")" rev-parse --show-toplevel)"
rm -rf "$out"
mkdir -p "$out"
cp -r "tests/fuzz/corpus/$target" "$out/corpus"
start=$SECONDS
nice -n 19 cargo +nightly fuzz run --fuzz-dir tests/fuzz "$target" "$out/corpus" -- \
    -max_total_time=1000000 -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
    >"$out/log" 2>&1 &
cargo_pid=$!
pid=""
cpu=0
while kill -0 "$cargo_pid" 2>/dev/null; do
    sleep 20
    [ -z "$pid" ] && pid=$(pgrep -f "release/$target .*$out/corpus" | head -1)
    [ -z "$pid" ] && continue
    ticks=$(awk '{print $14 + $15}' "/proc/$pid/stat" 2>/dev/null || echo 0)
    cpu=$((ticks / $(getconf CLK_TCK)))
    echo "$(date +%T) cpu=${cpu}s" >"$out/cpu"
    if [ "$cpu" -ge "$limit" ]; then
        kill -INT "$pid"
        break
    fi
done
wait "$cargo_pid"
echo "target=$target cpu=${cpu}s wall=$((SECONDS - start))s" >>"$out/cpu"
