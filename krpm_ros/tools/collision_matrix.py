"""collision_matrix: the self-collision pairs of an arm to disable, sampled (MoveIt's setup assistant's
collision matrix), printed as the `disabled` list of an arm file's `collision` block (config/README.md)."""

import sys

from krpm_ros.bag.cli import tool_parser
from krpm_ros.core.arm_file import ArmFileError, find_arm_file, load_arm
from krpm_ros.core.collision import sampled_collision_matrix


def parse_args(argv):
    parser = tool_parser(
        'collision_matrix',
        'Sample an arm\'s joint angles and print the pairs of its collision capsules that never come near each\n'
        'other or always touch, as the `disabled` list of its arm file\'s `collision` block.',
        ['collision_matrix panda.yaml', 'collision_matrix my_arm.yaml --samples 100000'])
    parser.add_argument('arm_file', help='arm data file (a bare name is looked up in the package\'s config folder)')
    parser.add_argument('--samples', type=int, default=10000, help='random configurations (default 10000)')
    parser.add_argument('--near', type=float, default=0.02, help='never nearer than this, m: never collide '
                        '(default 0.02, rrl_node\'s self_collision_proximity_threshold)')
    parser.add_argument('--touching', type=float, default=0.01, help='always nearer than this, m: always touch '
                        '(default 0.01, rrl_node\'s collision_halt_distance)')
    return parser.parse_args(argv)


def main(argv=None):
    """Entry point of the collision_matrix executable; returns the exit code."""
    args = parse_args(argv)
    try:
        arm = load_arm(find_arm_file(args.arm_file))
    except (ArmFileError, FileNotFoundError) as e:
        print(f'collision_matrix: {e}', file=sys.stderr)
        return 1
    if not arm.capsules:
        print(f'collision_matrix: {args.arm_file} has no collision capsules', file=sys.stderr)
        return 1
    pairs = sampled_collision_matrix(arm, args.samples, near=args.near, touching=args.touching)
    print('  disabled:  # collision_matrix ' + ' '.join(sys.argv[1:] if argv is None else argv))
    for a, b, why in pairs:
        print(f'    - [{arm.frames[a]}, {arm.frames[b]}]  # {why}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
