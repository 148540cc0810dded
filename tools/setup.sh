#!/usr/bin/env bash
# Idempotent set-up for a fresh Debian 12 machine (or this checkout's CI):
#   1. Debian packages listed in tools/apt-packages.txt (only those missing),
#   2. a virtualenv in .venv with the cranecat package (editable) and test tools,
#   3. the control hot path compiled with Cython (optional; bit-identical to the Python),
#   4. the offline PlatformIO core in .piocore (no PlatformIO registry needed),
#   5. the firmware built for the host (build/hostsim: what the emulated slaves run).
# Re-running is cheap: each step is skipped when already done.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)

say() { printf '\033[1m[setup]\033[0m %s\n' "$*" >&2; }

# --- 1. Debian packages -----------------------------------------------------
missing=()
while read -r pkg; do
  [[ -z "$pkg" || "$pkg" == \#* ]] && continue
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done < tools/apt-packages.txt
if ((${#missing[@]})); then
  say "installing Debian packages: ${missing[*]}"
  SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# --- 2. Python virtualenv ---------------------------------------------------
PY=${PYTHON:-python3}
if [[ ! -x .venv/bin/python ]]; then
  say "creating virtualenv .venv"
  "$PY" -m venv .venv
fi
stamp=.venv/.cranecat-installed
if [[ ! -f $stamp || host/pyproject.toml -nt $stamp ]]; then
  say "installing cranecat and its dependencies into .venv (pip)"
  .venv/bin/python -m pip install -q --upgrade pip >/dev/null
  .venv/bin/python -m pip install -q -e 'host[test,speedups]'
  touch "$stamp"
fi

# --- 3. Compiled control hot path (Cython; skipped when up to date) -----------
# Optional: without it the same modules run as Python, ~25 % slower, bit-identical.
if ! .venv/bin/python -m cranecat.speedups build 2>.venv/speedups.log | { grep -v "up to date" || true; } \
    | sed 's/^/[setup] /' >&2; then
  say "warning: compiling the control hot path failed (see .venv/speedups.log); running it as Python"
fi

# --- 4. Offline PlatformIO core ---------------------------------------------
if [[ -x tools/pio-offline/provision.sh ]]; then
  tools/pio-offline/provision.sh
fi

# --- 5. The firmware built for the host (the emulated slaves; skipped when up to date) ---
.venv/bin/python -m cranecat.emu.firmware_lib | { grep -v "up to date" || true; } | sed 's/^/[setup] /' >&2
say "ready ($root)"
