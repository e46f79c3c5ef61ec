#!/usr/bin/env bash
# One entry point for a fresh Debian machine (root or sudo):
#   ./dev.sh demo    install what is missing, then run the end-to-end demo
#   ./dev.sh test    install what is missing, then run the test suite
# Extra arguments after `test` go to pytest.
set -euo pipefail
cd "$(dirname "$0")"

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

ensure_system() {
    # arguments: extra Debian packages, each checked by the command of the same name
    local need=()
    local extra
    for extra in "$@"; do
        command -v "$extra" >/dev/null 2>&1 || need+=("$extra")
    done
    command -v liggghts >/dev/null 2>&1 || need+=(liggghts)
    command -v mpirun >/dev/null 2>&1 || need+=(openmpi-bin)
    if ! command -v python3 >/dev/null 2>&1; then need+=(python3 python3-venv python3-dev); fi
    if command -v python3 >/dev/null 2>&1 && ! python3 -c "import venv, ensurepip" >/dev/null 2>&1; then
        need+=(python3-venv)
    fi
    if [ ${#need[@]} -gt 0 ]; then
        echo "==> apt-get install ${need[*]}"
        $SUDO apt-get update -qq
        DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need[@]}"
    fi
}

ensure_venv() {
    local stamp=.venv/.installed-$(sha256sum pyproject.toml | cut -c1-16)
    if [ ! -f "$stamp" ]; then
        echo "==> creating the virtual environment .venv"
        python3 -m venv .venv
        .venv/bin/python -m pip install -q --upgrade pip
        .venv/bin/python -m pip install -q -e ".[test]"
        rm -f .venv/.installed-*
        touch "$stamp"
    fi
}

case "${1:-}" in
    demo)
        ensure_system; ensure_venv
        exec .venv/bin/python -m orchestrator demo
        ;;
    test)
        shift
        # chromium: the report tests look at report.html in a real (headless) browser
        ensure_system chromium; ensure_venv
        # compiled kernel variants (generated modules and numba's machine code beside them)
        # in the user's cache, which outlives a fresh clone (CI clones anew for every run), so
        # each variant is compiled once per machine; the cache key covers every kernel source
        # module, so a changed kernel never reuses a stale variant; an explicit setting wins
        export JKR_KERNEL_CACHE_DIR="${JKR_KERNEL_CACHE_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/jkr_kernel}"
        # compile every variant up front (seconds when cached), not inside a timed test
        PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}" .venv/bin/python tests/kernel_scenes.py --warm
        exec .venv/bin/python -m pytest "$@"
        ;;
    *)
        echo "usage: ./dev.sh demo | ./dev.sh test [pytest args]" >&2
        exit 2
        ;;
esac
