#!/usr/bin/env bash
# cranecat's two commands. Both set everything up first (Debian packages, .venv,
# offline PlatformIO), so they work on a fresh Debian 12 machine.
#   ./dev.sh demo [ARGS]   hardware-free crane session (emulated slaves + real master + plant)
#   ./dev.sh test [ARGS]   every test (generator check, ruff, mypy, Python, firmware native + AVR builds)
set -euo pipefail
cd "$(dirname "$0")"
cmd=${1:-}
shift || true
case "$cmd" in
  demo)
    tools/setup.sh
    exec tools/env.sh cranecat demo "$@"
    ;;
  test)
    tools/setup.sh
    tools/env.sh cranecat gen --check
    echo "[test] ruff (lint)" >&2
    tools/env.sh ruff check --config host/pyproject.toml host benchmarks tests
    echo "[test] mypy (types)" >&2
    tools/env.sh mypy --config-file host/pyproject.toml
    exec tools/env.sh python -m pytest -q -p no:cacheprovider tests "$@"
    ;;
  *)
    echo "usage: ./dev.sh demo|test [ARGS]" >&2
    exit 2
    ;;
esac
