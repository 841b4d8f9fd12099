#!/usr/bin/env bash
# Set up (quick when nothing changed), then run the test suite.
# Extra arguments go to pytest, e.g. scripts/test.sh -k rrl -x
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
cd "$ROOT"
. ./env.sh
# pytest's own exit code is kept: 5 ("no tests collected") fails as well; -rs shows why each skip skipped.
exec python -m pytest test -q -rs "$@"
