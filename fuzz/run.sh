#!/usr/bin/env bash
# Runs every fuzz target for a bounded time: fuzz/run.sh [SECONDS_PER_TARGET] [TARGET...]
#
# Installs what it needs (the nightly toolchain is expected; cargo-fuzz comes from crates.io),
# writes the seed corpora (make_seeds.py), then runs each target for SECONDS_PER_TARGET
# (default 60) with libFuzzer, JOBS targets at a time (default 1; nproc is the useful
# maximum). The growing corpus is kept in fuzz/corpus/<target>/ (seeds in fuzz/seeds/),
# crashers land in fuzz/artifacts/<target>/, and each run's log in fuzz/logs/<target>.log,
# whose last lines give executions and coverage. Not part of the default CI.
set -euo pipefail
cd "$(dirname "$0")"
SECS="${1:-60}"
shift || true
TARGETS=("$@")
if [ ${#TARGETS[@]} -eq 0 ]; then
    TARGETS=(npy nrrd nifti mrc pdb raw transfer_function)
fi
JOBS="${JOBS:-1}"
RSS_MB="${RSS_MB:-1024}"

if ! cargo +nightly --version >/dev/null 2>&1; then
    echo "run.sh: needs the nightly toolchain (rustup toolchain install nightly)" >&2
    exit 2
fi
if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
    cargo install cargo-fuzz --locked
fi
python3 make_seeds.py

# One build for all targets (ASan + SanitizerCoverage, debug assertions on, so integer
# overflow panics as it would in a debug build).
nice cargo +nightly fuzz build --debug-assertions

mkdir -p logs
run_one() {
    local t="$1"
    mkdir -p "corpus/$t" "artifacts/$t"
    # -timeout: one input taking longer than 10 s is a hang worth reporting;
    # -rss_limit_mb: a parser allocating beyond the 4 MiB budget by far is a bug too.
    # -fork=1 with -ignore_*: one worker process at a time that is restarted after a crash,
    # so one crasher does not end the run; every crasher is saved under artifacts/.
    local rc=0
    nice cargo +nightly fuzz run --debug-assertions "$t" "corpus/$t" "seeds/$t" -- \
        -max_total_time="$SECS" -timeout=10 -rss_limit_mb="$RSS_MB" -max_len=65536 \
        -fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1 \
        -artifact_prefix="artifacts/$t/" -print_final_stats=1 >"logs/$t.log" 2>&1 || rc=$?
    # Fork mode's status lines: "#<execs>: cov: <edges> ft: <features> corp: <n> ... crash: <n>".
    echo "$t: exit $rc; $(grep -E '^#[0-9]+: cov: ' "logs/$t.log" | tail -1)"
    return 0
}

running=0
for t in "${TARGETS[@]}"; do
    run_one "$t" &
    running=$((running + 1))
    if [ "$running" -ge "$JOBS" ]; then
        wait -n || true
        running=$((running - 1))
    fi
done
wait
crashers=$(find artifacts -type f 2>/dev/null | wc -l)
echo "crashers and timeouts found: $crashers (under fuzz/artifacts/)"
