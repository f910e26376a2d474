#!/usr/bin/env bash
# Run the test suite: ./test.sh [pytest options]   (installs what the tests need first)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
"$here/scripts/setup.sh" --test
cd "$here"
exec .venv/bin/python -m pytest -q "$@"
