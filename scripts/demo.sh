#!/usr/bin/env bash
# Set up (quick when nothing changed), then run the installed `demo` executable.
# Extra arguments go to demo, e.g. scripts/demo.sh --help
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
cd "$ROOT"
. ./env.sh
# The install tree keeps executables in lib/krpm_ros (where `ros2 run` looks), not on PATH.
exec "$ROOT/install/krpm_ros/lib/krpm_ros/demo" "$@"
