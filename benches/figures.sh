#!/usr/bin/env bash
# Reproduces the README's speed and cue figures in one run, side by side on this machine:
#   bash benches/figures.sh            # everything (~5 minutes on 2 quiet cores)
#   bash benches/figures.sh speed      # one section: speed | widths | cues | extinction | growth | raycast | fixed
#   ROUNDS=5 bash benches/figures.sh speed   # every fvr bench row the median of 5 rounds (`fvr bench --rounds`)
# Every row is one `fvr bench` (or example) invocation; the command is printed above its row.
# Figures are medians over the views; read ratios within one run, not across runs.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p fvr-cli
cargo build --release -q -p fvr-simd --example speedup
fvr=target/release/fvr
section=${1:-all}
uptime

row() { # label, then the fvr bench arguments
    local label=$1
    shift
    echo "\$ fvr bench $* --rounds ${ROUNDS:-1}" >&2
    "$fvr" bench "$@" --rounds "${ROUNDS:-1}" --json 2>/dev/null | python3 -c '
import json, sys
label = sys.argv[1]
d = json.load(sys.stdin)
g = lambda x: "-" if x is None else "%.2g" % x
for r in d["results"]:
    w = r.get("kernel_widths", [r["kernel_width"]] * 3)
    plain = str(w[0]) if w[1] == w[0] and w[2] == w[0] else ",".join(map(str, w))
    print("| %s | %s | %s | %s | %g | %s; %d (%.1f) | %s | %.3f | %.3f | %.3f | %.1f | %s |" % (
        label, r.get("precision", "f32"), r["backend"], r["threads"], r["sigma"],
        plain, r["view_kernel_width"], r["view_kernel_width_mean"],
        g(r["error"]), r["ms_per_view"], r["ms_per_view_min"], r["batch_ms_per_view"],
        r["prepare_ms"], g(r.get("envelope_ms"))))
' "$label"
}

header() {
    echo
    echo "| case | precision | backend | threads | sigma | plan w; view 0 w (mean) | error vs exact | ms/view median | ms/view min | batch ms/view | prepare ms | envelope ms |"
    echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
}

if [[ $section == all || $section == speed ]]; then
    echo "## N = 128, sigma = 2, 256^2 slice grid, 64 Fibonacci views"
    header
    row "plain, eps 3e-4" --phantom blobs:128 --views 64 --tolerance 3e-4 --sweep-threads 1,2
    row "plain, eps 3e-4, every slice point (--band full)" --phantom blobs:128 --views 64 \
        --tolerance 3e-4 --band full --threads 2
    row "plain, eps 1e-6" --phantom blobs:128 --views 64 --tolerance 1e-6 --sweep-threads 1,2
    row "plain, eps 1e-6, every slice point (--band full)" --phantom blobs:128 --views 64 \
        --tolerance 1e-6 --band full --threads 2
    row "plain, eps 1e-6, width fitted to the volume" --phantom blobs:128 --views 64 \
        --tolerance 1e-6 --widths fitted --sweep-threads 1,2
    row "exp R N = 2, eps 1e-6" --phantom blobs:128 --views 64 --tolerance 1e-6 \
        --cue exp --extinction 0.015625 --threads 2
    row "plain, eps 3e-4" --phantom blobs:128 --views 16 --tolerance 3e-4 --backend core
fi

if [[ $section == all || $section == widths ]]; then
    echo "## Speed against error by kernel width, N = 128, sigma = 2, 64 views, 2 threads"
    header
    row "width sweep" --phantom blobs:128 --views 64 --sweep-width 3,4,5,6,7,8,9 --threads 2
fi

if [[ $section == all || $section == cues ]]; then
    echo "## Depth cues, N = 64, eps 1e-4, R N = 2 (R = 1/32), 32 views"
    header
    for cue in none exp linear taylor:4 exp-paper; do
        ext=()
        [[ $cue != none ]] && ext=(--extinction 0.03125)
        row "cue $cue" --phantom blobs:64 --views 32 --tolerance 1e-4 --best-effort \
            --cue "$cue" "${ext[@]}" --sweep-backend simd,core --threads 1
    done
fi

if [[ $section == all || $section == extinction ]]; then
    echo "## Exponential cue against plain by R N, N = 128, eps 1e-6, 32 views"
    header
    for rn in 0 1 2 4 8; do
        ext=()
        [[ $rn != 0 ]] && ext=(--cue exp --extinction "$(python3 -c "print($rn / 128)")")
        row "R N = $rn" --phantom blobs:128 --views 32 --tolerance 1e-6 "${ext[@]}" --threads 2
        [[ $rn != 0 ]] && row "R N = $rn, fitted widths" --phantom blobs:128 --views 32 \
            --tolerance 1e-6 "${ext[@]}" --threads 2 --cue-widths fitted
    done
fi

if [[ $section == all || $section == growth ]]; then
    echo "## Growth of the per-view time, eps 3e-4, 2 threads"
    echo "\$ fvr bench --phantom blobs --sweep-n 32,64,128,256 --tolerance 3e-4 --views 32" >&2
    "$fvr" bench --phantom blobs --sweep-n 32,64,128,256 --tolerance 3e-4 --views 32 --json \
        2>/dev/null | python3 -c '
import json, sys
d = json.load(sys.stdin)
for r in d["results"]:
    print("N = %d: %.3f ms/view (min %.3f), error %.2g, prepare %.1f ms" % (
        r["n"], r["ms_per_view"], r["ms_per_view_min"], r["error"], r["prepare_ms"]))
print("fitted growth:", json.dumps(d["growth"]))
'
fi

if [[ $section == all || $section == raycast ]]; then
    echo "## Fourier against the SIMD ray caster, N = 256, exp R N = 2, 2 threads"
    echo "\$ target/release/examples/speedup 256 1e-3 2 2 5 1e-4" >&2
    target/release/examples/speedup 256 1e-3 2 2 5 1e-4
fi

if [[ $section == all || $section == fixed ]]; then
    echo "## Fixed point against f32, fvr-core, one thread, N = 32, eps 1e-3"
    header
    for p in f32 q31 q15; do
        row "plain" --phantom blobs:32 --views 32 --tolerance 1e-3 --backend core --precision "$p"
    done
fi
