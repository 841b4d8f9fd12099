"""plot_bag: figures and a table from a bag recorded from krpm_ros nodes.

    plot_bag BAG [-o OUT] [--arm-file krpm4.yaml]

Any bag with joint_states gives joint traces, the hand path and (with
rrl_node's ~/status) the weights A over time.  A bag of the demo (maneuvers
labelled on /krpm_demo/maneuver) also gives the paper's Figures 2 to 6, the
step-size study and table.md, judged from the recorded data (krpm_ros.demo.report).
"""

import argparse
import sys
from pathlib import Path

from krpm_ros.bag.reader import BagError, read_info
from krpm_ros.demo.report import plot


def main(argv=None):
    """Entry point of `ros2 run krpm_ros plot_bag`."""
    parser = argparse.ArgumentParser(prog='plot_bag', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bag', help='bag directory (or .mcap file)')
    parser.add_argument('-o', '--output', default=None, help='folder for the figures (default: BAG_plots)')
    parser.add_argument('--arm-file', default='krpm4.yaml', help='arm file of the recorded arm')
    args = parser.parse_args(argv)
    out = Path(args.output or f'{args.bag.rstrip("/")}_plots')
    try:
        info = read_info(args.bag)
        if info.truncated:
            print(f'plot_bag: warning: {args.bag} is truncated; plotting what it holds', file=sys.stderr)
        files = plot(args.bag, out, args.arm_file)
    except BagError as e:
        print(f'plot_bag: {e}', file=sys.stderr)
        return 1
    for f in files:
        print(f)
    return 0


if __name__ == '__main__':
    sys.exit(main())
