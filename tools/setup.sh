#!/usr/bin/env bash
# Idempotent set-up for a fresh Debian 12 machine (or this checkout's CI):
#   1. Debian packages listed in tools/apt-packages.txt (only those missing),
#   2. a virtualenv in .venv with the cranecat package (editable) and test tools,
#   3. the offline PlatformIO core in .piocore (no PlatformIO registry needed),
#   4. the firmware built for the host (build/hostsim: what the emulated slaves run).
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
  SUDO=""
  if [[ $(id -u) -ne 0 ]]; then
    if ! command -v sudo >/dev/null 2>&1; then
      say "error: missing Debian packages: ${missing[*]}"
      say "installing them needs root and sudo is not available; as root run:"
      say "  apt-get install --no-install-recommends ${missing[*]}"
      say "then run this again"
      exit 1
    fi
    SUDO="sudo"
  fi
  say "installing Debian packages: ${missing[*]}"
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
  .venv/bin/python -m pip install -q -e 'host[test]'
  touch "$stamp"
fi

# --- 3. Offline PlatformIO core ---------------------------------------------
if [[ -x tools/pio-offline/provision.sh ]]; then
  tools/pio-offline/provision.sh
fi

# --- 4. The firmware built for the host (the emulated slaves; skipped when up to date) ---
.venv/bin/python -m cranecat.emu.firmware_lib | { grep -v "up to date" || true; } | sed 's/^/[setup] /' >&2
say "ready ($root)"
