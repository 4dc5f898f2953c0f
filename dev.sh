#!/usr/bin/env bash
# Set-up and the two jobs of the README, on a fresh machine:
#   bash dev.sh main   - install into .venv, then run the main job (the paper's case studies)
#   bash dev.sh test   - install into .venv, then run the test suite
#   bash dev.sh quick  - install into .venv, then run the fast subset (not slow, not browser)
#   bash dev.sh setup  - only install into .venv
set -euo pipefail
cd "$(dirname "$0")"
PY=${PYTHON:-python3}

setup() {
  if [ ! -x .venv/bin/python ]; then
    "$PY" -m venv .venv
  fi
  .venv/bin/python -m pip install --quiet --upgrade pip
  .venv/bin/python -m pip install --quiet -e ".[all]"
}

case "${1:-}" in
  main)
    setup
    shift
    exec .venv/bin/synergrasp reproduce --out "${OUT:-report}" "$@"
    ;;
  test)
    setup
    shift
    exec .venv/bin/python -m pytest -q "$@"
    ;;
  setup)
    setup
    ;;
  quick)
    setup
    shift
    exec .venv/bin/python -m pytest -q -m "not slow and not browser" "$@"
    ;;
  *)
    echo "usage: bash dev.sh main|test|quick|setup [extra arguments]" >&2
    exit 2
    ;;
esac
