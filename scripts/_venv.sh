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
export PYTHONPATH="$ROOT${PYTHONPATH:+:$PYTHONPATH}"
