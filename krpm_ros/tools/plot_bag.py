"""plot_bag: figures and a table from a bag recorded from krpm_ros nodes.

    plot_bag BAG [-o OUT] [--arm-file panda.yaml]

Any bag with joint_states gives joint traces, the hand path (X-Z for a planar
arm; X-Y and X-Z for a spatial one) with the straight line of each move_to and
(with rrl_node's ~/status) the weights A over time.  The arm is the shipped one
whose joints the bag names, unless --arm-file says.  What cannot be plotted is
said, with why; no joint_states: nothing is plotted and the exit code is 1.  A bag of the demo (maneuvers
labelled on /krpm_demo/maneuver) also gives the paper's Figures 2 to 6, the
step-size study and table.md, judged from the recorded data (krpm_ros.demo.report).
"""

import argparse
import sys
from pathlib import Path

from krpm_ros.bag.reader import BagError, read_info
from krpm_ros.core.arm_file import ArmFileError
from krpm_ros.demo.report import PlotError, plot


def main(argv=None):
    """Entry point of `ros2 run krpm_ros plot_bag`; returns the exit code (1 when nothing was plotted)."""
    parser = argparse.ArgumentParser(prog='plot_bag', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bag', help='bag directory (or .mcap file)')
    parser.add_argument('-o', '--output', default=None, help='folder for the figures (default: BAG_plots)')
    parser.add_argument('--arm-file', default=None,
                        help='arm file of the recorded arm (default: the shipped arm with the joints of the bag)')
    args = parser.parse_args(argv)
    out = Path(args.output or f'{args.bag.rstrip("/")}_plots')
    notes = []
    try:
        info = read_info(args.bag)
        if info.truncated:
            print(f'plot_bag: warning: {args.bag} is truncated; plotting what it holds', file=sys.stderr)
        files = plot(args.bag, out, args.arm_file, notes)
    except (BagError, PlotError, ArmFileError, OSError) as e:
        print(f'plot_bag: nothing plotted: {e}', file=sys.stderr)
        return 1
    for note in notes:
        print(f'plot_bag: not plotted: {note}', file=sys.stderr)
    for f in files:
        print(f)
    return 0


if __name__ == '__main__':
    sys.exit(main())
