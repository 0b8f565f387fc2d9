# Sourced by scripts/run and scripts/test: create the project's virtual
# environment on first use, reuse it afterwards, and set the environment that
# makes numba and MPI behave the same on every machine.
set -euo pipefail
# EXTRAS (e.g. "test", set by scripts/test) names optional dependency groups to install too.
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
EXTRAS="${EXTRAS:-}"
STAMP="$VENV/.installed-${EXTRAS:-base}-$(sha256sum "$ROOT/pyproject.toml" | cut -c1-16)"
if [ ! -f "$STAMP" ]; then
    PY="${PYTHON:-python3}"
    if [ ! -x "$VENV/bin/python" ]; then
        echo "creating $VENV (first use)" >&2
        "$PY" -m venv "$VENV"
    fi
    "$VENV/bin/python" -m pip install --quiet --upgrade pip >&2
    "$VENV/bin/python" -m pip install --quiet -e "$ROOT${EXTRAS:+[$EXTRAS]}" >&2
    rm -f "$VENV"/.installed-"${EXTRAS:-base}"-*
    touch "$STAMP"
fi
export PATH="$VENV/bin:$PATH"
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$ROOT/.numba_cache}"
export NUMBA_THREADING_LAYER="${NUMBA_THREADING_LAYER:-omp}"
# Kernels for the generic x86-64 target, not this CPU's: a kernel numba compiles in the process and
# the same kernel loaded from its cache then give the same bits (with the host's AVX-512 code they
# differed by an ulp, tests/scene/test_cache_reproducibility.py), and on this machine the SPH step
# ran 2.0-2.3x faster (scripts/bench_vs_peers.py, 96 512 particles: 1.27-1.49 against 2.78-2.95 us
# per particle-step).  NUMBA_CPU_NAME=host in the environment restores the native target.
export NUMBA_CPU_NAME="${NUMBA_CPU_NAME:-generic}"
if [ "$NUMBA_CPU_NAME" = host ]; then unset NUMBA_CPU_NAME; fi
export PYTHONPATH="$ROOT${PYTHONPATH:+:$PYTHONPATH}"
