"""study: every weighting on five arms over one seeded maneuver set (krpm_ros.demo.study); a markdown
table, a plot and what the numbers say in out/study-DATE-TIME/."""

import argparse
import time
from pathlib import Path

from krpm_ros.demo.study import default_config, figure4_findings, run_study, study_arms, write_study


def main(argv=None):
    """Entry point of the study executable; returns the exit code."""
    parser = argparse.ArgumentParser(prog='study', description=__doc__)
    parser.add_argument('--targets', type=int, default=50, help='random targets of each kind per arm (default 50)')
    parser.add_argument('--seed', type=int, default=2026, help='of the maneuvers (default 2026)')
    parser.add_argument('-o', '--out', type=Path, default=Path('out') / time.strftime('study-%Y%m%d-%H%M%S'),
                        help='output directory')
    args = parser.parse_args(argv)
    if args.targets < 1:
        parser.error('--targets must be >= 1')
    rows = run_study(default_config(), args.targets, args.seed, progress=lambda line: print(line, flush=True))
    print('[study] the paper\'s Figure 4 finding on each arm...', flush=True)
    found = figure4_findings(study_arms(default_config()), range(args.seed, args.seed + 10))
    command = f'study --targets {args.targets} --seed {args.seed}'
    print(f'[study] {write_study(rows, args.out, found, command)} and reached.png')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
