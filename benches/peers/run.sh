#!/usr/bin/env bash
# Peer benchmark: FINUFFT, ducc0 and FFTW on fvr's per-view problem (see README.md).
#
#   benches/peers/run.sh --n 128 --views 64 --threads 2 --json out.json [--dump-dir DIR] ...
#
# Creates benches/.venv (gitignored) if it is missing, installs the pinned packages of
# requirements.txt plus pyfftw (falling back to scipy.fft if pyfftw will not install), then
# runs peers.py with all arguments passed through.  It is a manual benchmark: it does nothing
# when CI is set, unless FVR_PEERS_IN_CI=1.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$(dirname "$here")/.venv"

if [[ -n "${CI:-}" && "${FVR_PEERS_IN_CI:-0}" != "1" ]]; then
    echo "benches/peers/run.sh: skipped (CI is set; FVR_PEERS_IN_CI=1 forces it)"
    exit 0
fi

PYTHON="${PYTHON:-python3}"
if [[ ! -x "$venv/bin/python" ]]; then
    echo "creating $venv" >&2
    "$PYTHON" -m venv "$venv"
fi

stamp="$venv/.fvr-peers-installed"
want="$(cat "$here/requirements.txt"; echo "pyFFTW==0.15.1")"
if [[ ! -f "$stamp" ]] || [[ "$(cat "$stamp")" != "$want" ]]; then
    echo "installing peer packages into $venv" >&2
    "$venv/bin/python" -m pip install -q -r "$here/requirements.txt"
    if ! "$venv/bin/python" -m pip install -q "pyFFTW==0.15.1"; then
        echo "WARNING: pyfftw did not install; peers.py falls back to scipy.fft (workers=threads)" >&2
        "$venv/bin/python" -m pip install -q "scipy==1.17.1"
    fi
    printf '%s' "$want" > "$stamp"
fi

exec "$venv/bin/python" "$here/peers.py" "$@"
