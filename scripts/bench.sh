#!/usr/bin/env bash
# Every benchmark: prints the tables and writes the figures to out/bench/*.json.
# Not part of the tests' pass/fail. Sets up first (scripts/setup.sh), then installs
# what the benchmarks compare against (requirements/bench.txt: pinocchio) into .venv.
#   bash scripts/bench.sh            # full run (most of it the 10-minute memory run at 1 kHz)
#   bash scripts/bench.sh --quick    # shorter runs of everything
# Each benchmark that starts nodes isolates its ROS domain itself (test/ros_support.py: isolate_ros).
# bench/start_time.py builds a fresh colcon workspace (a few minutes): a user's first start.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
QUICK=0
[[ "${1:-}" == "--quick" ]] && QUICK=1

bash scripts/setup.sh
stamp="$(sha256sum requirements/bench.txt | cut -d' ' -f1)"
if [[ "$(cat .venv/.krpm-bench 2>/dev/null)" != "$stamp" ]]; then
  echo "[bench] installing requirements/bench.txt (pinocchio)..."
  .venv/bin/python -m pip install --quiet --disable-pip-version-check --no-input -r requirements/bench.txt \
    2> >(grep -v "^WARNING: Location '.*' is ignored" >&2)
  echo "$stamp" >.venv/.krpm-bench
fi
set +u
source env.sh
set -u
mkdir -p out/bench
# One core for the core timings (the machine has 2; the other takes the noise).
if ((QUICK)); then
  taskset -c 1 python bench/core_bench.py --targets 200 --repeat 10
  python bench/wake_cost.py --seconds 2
  python bench/message_cost.py --seconds 10
  python bench/mock_floor.py --seconds 10
  python bench/node_latency.py --seconds 10
  python bench/node_latency.py --rates 500 --busy --seconds 10 --json out/bench/node_latency_busy.json
  python bench/node_latency.py --rates 500 --seconds 10 --arm-file panda.yaml --obstacles 10
  python bench/node_latency.py --rates 500 --seconds 10 --udp
  python bench/service_round_trip.py --calls 100
  python bench/node_memory.py --minutes 1
  python bench/start_time.py
  python bench/concurrent_start.py --nodes 1 3
else
  taskset -c 1 python bench/core_bench.py
  python bench/wake_cost.py
  python bench/message_cost.py --seconds 30 --repeat 3
  python bench/mock_floor.py --seconds 30
  python bench/node_latency.py --seconds 30
  python bench/node_latency.py --rates 500 --busy --seconds 30 --json out/bench/node_latency_busy.json
  python bench/node_latency.py --rates 500 --seconds 30 --arm-file panda.yaml --obstacles 10
  python bench/node_latency.py --rates 500 --seconds 30 --udp
  python bench/service_round_trip.py --calls 500
  python bench/node_memory.py --minutes 10
  python bench/start_time.py
  python bench/concurrent_start.py
fi
python -m krpm_ros.tools.study -o docs/study  # the study's table for the README's seed: docs/study/table.md
echo "[bench] figures in out/bench/*.json, docs/performance.md and docs/study/"
