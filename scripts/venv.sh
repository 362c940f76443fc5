# shellcheck shell=bash
# Sourced by test.sh and run.sh: `ensure_venv` makes .venv under the project
# root with the pinned packages of tests/python/requirements.txt, once; it is
# rebuilt when the requirements or the interpreter change.
#
# PYTHON may name the interpreter (default: python3). On Debian images where
# `python3 -m venv` fails because ensurepip is missing, python3-venv is
# installed with apt-get (as root only; otherwise the error says what to do).

ensure_venv() {
    local root venv req python stamp want
    root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
    venv="$root/.venv"
    req="$root/tests/python/requirements.txt"
    python="${PYTHON:-python3}"
    if ! command -v "$python" >/dev/null 2>&1; then
        echo "error: $python not found; install Python 3.11 (or set PYTHON)" >&2
        return 1
    fi
    want="$("$python" -c 'import sys; print(sys.version)' | head -n1) $(sha256sum "$req" | cut -d' ' -f1)"
    stamp="$venv/.trms-requirements"
    if [[ -x "$venv/bin/python" && -f "$stamp" && "$(cat "$stamp")" == "$want" ]]; then
        return 0
    fi
    echo "== setting up $venv (pinned packages of tests/python/requirements.txt)"
    rm -rf "$venv"
    if ! "$python" -m venv "$venv"; then
        rm -rf "$venv"
        if [[ "$(id -u)" == 0 ]] && command -v apt-get >/dev/null 2>&1; then
            echo "== python3 -m venv failed (ensurepip missing?): installing python3-venv"
            apt-get update -q
            DEBIAN_FRONTEND=noninteractive apt-get install -y -q python3-venv
            "$python" -m venv "$venv"
        else
            echo "error: '$python -m venv' failed; on Debian/Ubuntu: sudo apt-get install python3-venv" >&2
            return 1
        fi
    fi
    "$venv/bin/python" -m pip install --disable-pip-version-check --no-input -q -r "$req"
    echo "$want" > "$stamp"
}
