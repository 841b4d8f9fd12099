#!/usr/bin/env bash
# Re-record the reference maneuvers in bags/ (one bag per figure) from the real nodes,
# when a change of behaviour is intended; test/test_reference_bags.py replays them.
#   bash scripts/record_reference_bags.sh [figure2 figure3 figure4 figure5 figure6 steps_]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
cd "$ROOT"
. ./env.sh
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
for figure in "${@:-figure2 figure3 figure4 figure5 figure6 steps_}"; do
  for f in $figure; do
    name="${f%_}"
    echo "[reference] $name"
    "$ROOT/install/krpm_ros/lib/krpm_ros/demo" --only "$f" -o "$work/$name" >"$work/$name.log" 2>&1 ||
      { cat "$work/$name.log"; exit 1; }
    rm -rf "bags/$name"
    mkdir -p bags
    cp -r "$work/$name/bag" "bags/$name"
    du -sh "bags/$name"
  done
done
