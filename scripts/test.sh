#!/usr/bin/env bash
# Install what the tests need (Python test extras, Debian's Chromium for the browser tests and caddy for
# the container tests), then run
# lint (ruff), the type checker (mypy) and every test (pytest, browser tests included).
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -x /usr/bin/chromium ]; then
  echo "== installing Debian's Chromium for the browser tests"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium >/dev/null
fi

if ! command -v caddy >/dev/null 2>&1; then
  echo "== installing Debian's caddy (tests/docker validates and runs docker/Caddyfile with it)"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq caddy >/dev/null
fi

echo "== installing colmas with its test extras"
PIP_ROOT_USER_ACTION=ignore python3 -m pip install -q -e '.[test]'

echo "== ruff"
python3 -m ruff check colmas_app tests scripts benchmarks
echo "== mypy"
python3 -m mypy colmas_app
echo "== pytest"
python3 -m pytest -q "$@"
