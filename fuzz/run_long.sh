#!/usr/bin/env bash
# Long libFuzzer runs of the cargo-fuzz targets, outside CI: every target (or those named) for
# SECONDS each (default 600), two at a time under `nice -n 10`, with the limits of the issue's
# acceptance (2 GB of memory, 10 s per case). Run from anywhere:
#   fuzz/run_long.sh [SECONDS] [TARGET...]
# Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`). The seed corpus is
# made from data/ and the library's writers (`cargo run --release --example fuzz -- seeds
# fuzz/corpus`) when fuzz/corpus is absent. Logs go to fuzz/logs/TARGET.log, findings (crashes,
# timeouts, OOMs, units over 1 s) to fuzz/artifacts/TARGET/; the last line per target is
# libFuzzer's final status (executions, cov, ft, corpus).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
secs="${1:-600}"
shift || true
cd "$here"
if [ ! -d corpus ]; then
    (cd .. && cargo run --release --example fuzz -- seeds fuzz/corpus)
fi
cargo +nightly fuzz build
mapfile -t all < <(cargo +nightly fuzz list)
targets=("${@:-${all[@]}}")
mkdir -p logs
bin="target/x86_64-unknown-linux-gnu/release"
run_one() {
    local t="$1"
    mkdir -p "artifacts/$t"
    nice -n 10 "$bin/$t" "corpus/$t" -artifact_prefix="artifacts/$t/" \
        -max_total_time="$secs" -rss_limit_mb=2048 -malloc_limit_mb=2048 -timeout=10 \
        -report_slow_units=1 -print_final_stats=1 >"logs/$t.log" 2>&1 || true
    echo "$t: $(grep -E '^#[0-9]+[[:space:]]+DONE' "logs/$t.log" | tail -1)"
}
export -f run_one
export secs bin
printf '%s\n' "${targets[@]}" | xargs -P 2 -I{} bash -c 'run_one {}'
