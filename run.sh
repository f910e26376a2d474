#!/usr/bin/env bash
# Run the viewer: ./run.sh [MODEL] [options]   (see README.md; ./run.sh --help)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
"$here/scripts/setup.sh"
exec "$here/.venv/bin/python" "$here/main.py" "$@"
