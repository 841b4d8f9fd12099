"""Core speed and reach quality, with pinocchio measured in the same run.

    bash scripts/bench.sh                      # every benchmark; installs pinocchio first
    source env.sh && taskset -c 1 python bench/core_bench.py [--targets 1000] [--json out/bench/core.json]

1. One RRL step (krpm_ros.rrl.rrl_step: FK + Jacobian + graded weights + eq. 8,
   numpy arrays in and out) on the paper's 4-joint arm and the 7-joint Panda, also as the servo calls it
   (the hard reach limits checked; and on the limits, joints held by the bounded law; and with all three
   null-space objectives on: posture, manipulability, limit distance);
   beside it pinocchio's computeFrameJacobian + the same weighted solve in
   numpy, and the largest difference of the two rate vectors.
2. Goal move (s = 80 + the NR trim, graded): the Figure 4 maneuver, and a
   Panda maneuver of similar size (hand 0.47 m of its 1.2 m reach, and 1.32 rad).
3. Reach quality: targets = FK of random joint vectors inside the limits
   (numpy default_rng(2026); a continuous joint within +-pi), each goal-moved from the arm's default pose
   with rrl_node's defaults (graded, hard limits, joint-space fallback). Success =
   hand within 1e-6 m and 1e-6 rad, every row of the path inside the limits.  The arms: the paper's, the
   shipped Panda, UR5 and xArm7, and seven arms of example-robot-data (requirements/bench.txt; skipped
   when it is not installed): UR10, Kinova Jaco 2, Talos's left arm, Unitree Z1, PR2's and Baxter's left
   arms, Tiago's.
   Also the paper's straight line alone, with its failure modes and its time,
   and whether the p95 with the fallback meets the 3 ms target.
4. A tick's jerk-limited profile (core/jerk.py, ruckig), on the paper's arm and the Panda at 50 rad/s^3:
   the servo's rates toward new ones (JerkLimitedRates, each tick while the rates change with jerk_limits
   set) and a plan's tracking onto its reference state (JerkLimitedTracking, each tick of a plan executed
   with them).
5. A tick's collision stages on the Panda (its 10 self pairs and 10 primitives, boxes, spheres and cylinders
   placed at random 0.3-0.6 m from the frames of its ready pose): the check of every pair (CollisionCheck.near, each
   tick), and both stages with an obstacle near (steering and slowing); beside it coal's distance of every
   pair of the same geometry (coal.distance, as pinocchio's collision checking calls it), the same run.
6. A move_to's path checked for collisions on the Panda, in the same scene: its 80-step plan of (2), rows and
   a configuration every 0.01 rad between them (collision.path_contact).  A plan is checked so before it
   runs, and the path ahead again at each collision_object that adds or moves an object while it executes.
Timings: median with min and max over repeated runs (per call).
"""

import argparse
import sys
import sysconfig
import time
import timeit
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numba
import numpy as np

from krpm_ros.core.arm_file import arm_from_urdf, load_arm
from krpm_ros.core.collision import obstacles_from, path_contact, segment_configurations
from krpm_ros.core.collision_avoidance import AvoidCollisions, CollisionCheck, SlowForCollisions
from krpm_ros.core.goal_move import goal_move
from krpm_ros.core.jerk import JerkLimitedRates, JerkLimitedTracking
from krpm_ros.core.kinematics import chain_frames, forward_kinematics, part_norms, planar_pose, task_error
from krpm_ros.core.objectives import NullSpaceObjectives
from krpm_ros.core.parameters import RRL_NODE
from krpm_ros.core.rrl import HardLimits, rrl_step
from krpm_ros.core.servo import ServoSettings
from krpm_ros.core.stage import TickState
from krpm_ros.core.weighting import make_weighting
from report import ROOT, add_json_option, print_table, progress, spread, summary, write_json  # bench/report.py
from scene import scatter  # bench/scene.py

CONFIG = ROOT / 'config'
GRADED = make_weighting('graded')
# Arms of example-robot-data (its URDFs, as their makers publish them): the file under its robots/ folder
# and the chain's base and tip links
REAL_ARMS = {'ur10': ('ur_description/urdf/ur10_robot.urdf', 'base_link', 'tool0'),
             'kinova': ('kinova_description/robots/kinova.urdf', 'base', 'j2s6s200_end_effector'),
             'talos_left_arm': ('talos_data/robots/talos_left_arm.urdf', 'arm_left_1_link', 'gripper_left_base_link'),
             'z1': ('z1_description/urdf/z1.urdf', 'link00', 'link06'),
             'pr2_left_arm': ('pr2_description/urdf/pr2.urdf', 'torso_lift_link', 'l_wrist_roll_link'),
             'tiago_arm': ('tiago_description/robots/tiago_no_hand.urdf', 'torso_lift_link', 'arm_7_link'),
             'baxter_left_arm': ('baxter_description/urdf/baxter.urdf', 'torso', 'left_wrist')}
FALLBACK_P95_TARGET_MS = 3.0  # target: the goal move with the joint-space fallback, on a quiet machine


def per_call(fn, number, repeat, scale):
    """summary() of the time of one call of fn (s times `scale`) over `repeat` runs of `number` calls."""
    fn()  # compiled / warm
    return summary(np.array(timeit.repeat(fn, number=number, repeat=repeat)) / number, scale)


def pinocchio_model(arm):
    """The arm as a pinocchio model and the frame id of its hand, or None without pinocchio."""
    try:
        import pinocchio as pin
    except ImportError:
        return None
    if arm.kind == 'spatial':
        model = pin.buildModelFromUrdf(str(CONFIG / 'panda.urdf'))
        return pin, model, model.getFrameId(arm.tip_frame)
    model, parent = pin.Model(), 0
    for i, origin in enumerate(arm.origins):  # planar: pitch joints (RY) along x
        parent = model.addJoint(parent, pin.JointModelRY(), pin.SE3(np.eye(3), origin[:3, 3]), f'joint{i + 1}')
    frame = pin.Frame('hand', parent, pin.SE3(np.eye(3), arm.tip[:3, 3]), pin.FrameType.OP_FRAME)
    return pin, model, model.addFrame(frame)


def step_bench(arm, number, repeat):
    q = arm.default_positions + 0.1
    direction, v = np.zeros(arm.n), np.full(arm.m, 0.01)
    ours = per_call(lambda: rrl_step(arm, GRADED, q, direction, v), number, repeat, 1e6)
    # As the servo calls it: the hard reach limits checked (no joint near one), and every limited joint on its
    # upper limit with a twist that needs them all (the bounded law holds them one by one)
    limits = HardLimits(arm.velocity_limits, arm.acceleration_limits, 0.01)
    checked = per_call(lambda: rrl_step(arm, GRADED, q, direction, v, hard_limits=limits), number, repeat, 1e6)
    edge = np.where(np.isfinite(arm.upper), arm.upper, q)
    held = per_call(lambda: rrl_step(arm, GRADED, edge, direction, v, hard_limits=limits), number, repeat, 1e6)
    joints = rrl_step(arm, GRADED, edge, direction, v, hard_limits=limits)[0].held  # None: none held
    every = NullSpaceObjectives(1.0, tuple(arm.default_positions), (), 1.0, 1.0)
    objectives = per_call(lambda: rrl_step(arm, GRADED, q, direction, v, hard_limits=limits, objectives=every),
                          number, repeat, 1e6)
    row = {'arm': arm.name, 'joints': arm.n, 'krpm_ros_us': ours, 'with_hard_limits_us': checked,
           'joints_held_us': held, 'joints_held': 0 if joints is None else int(joints.sum()),
           'with_objectives_us': objectives}
    reference = pinocchio_model(arm)
    if reference is None:
        row['pinocchio_us'] = 'not installed (bash scripts/bench.sh installs it)'
        return row
    pin, model, frame = reference
    data = model.createData()

    def pinocchio_step():
        J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[arm.rows]
        A_inv_JT = J.T / GRADED.weights(q, direction, arm.lower, arm.upper)[:, None]
        return A_inv_JT @ np.linalg.solve(J @ A_inv_JT, v)

    row['pinocchio_us'] = per_call(pinocchio_step, number, repeat, 1e6)
    row['pinocchio_version'] = pin.__version__
    row['max_rate_difference'] = float(np.abs(pinocchio_step() - rrl_step(arm, GRADED, q, direction, v)[0].rates).max())
    return row


def goal_move_bench(arm, start, target, number, repeat):
    result = goal_move(arm, start, target, 80, GRADED)
    linear, angular = part_norms(arm, task_error(arm, forward_kinematics(arm, start), target))
    timing = per_call(lambda: goal_move(arm, start, target, 80, GRADED), number, repeat, 1e3)
    return {'arm': arm.name, 'maneuver': f'{linear:.2f} m, {angular:.2f} rad', 'code': result.code.name,
            'nr_iterations': result.nr_iterations, 'time_ms': timing}


def real_arms():
    """The shipped spatial arms and those of REAL_ARMS, when example-robot-data is installed (its cmeel wheel
    puts the files under site-packages/cmeel.prefix/share/example-robot-data)."""
    arms = [load_arm(CONFIG / 'panda.yaml')] + [
        replace(arm_from_urdf((CONFIG / f'{name}.urdf').read_text(), base, tip, name), name=name)
        for name, base, tip in (('ur5', 'base_link', 'tool0'), ('xarm7', 'link_base', 'link7'))]
    robots = Path(sysconfig.get_paths()['purelib']) / 'cmeel.prefix' / 'share' / 'example-robot-data' / 'robots'
    if not robots.is_dir():
        progress('example-robot-data is not installed (bash scripts/bench.sh installs it): its arms are left out')
        return arms
    # The reach table needs no collision geometry: their meshes are not fitted
    return arms + [replace(arm_from_urdf((robots / path).read_text(), base, tip, name, collision=False), name=name)
                   for name, (path, base, tip) in REAL_ARMS.items()]


def reach_bench(arm, count, seed=2026):
    rng = np.random.default_rng(seed)
    ok, straight, failures, line_codes, times, cpu_times, line_times = 0, 0, Counter(), Counter(), [], [], []
    for i in range(count):
        target = forward_kinematics(arm, rng.uniform(np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi)))
        start = time.perf_counter()
        line = goal_move(arm, arm.default_positions, target, 80, GRADED, hard_limits=True)
        line_times.append(time.perf_counter() - start)
        line_codes[line.code.name] += 1
        start, cpu = time.perf_counter(), time.thread_time()
        r = goal_move(arm, arm.default_positions, target, 80, GRADED, hard_limits=True, fallback='joint_space')
        times.append(time.perf_counter() - start)
        cpu_times.append(time.thread_time() - cpu)  # without the time other processes took the core
        good = (r.reached and max(r.position_error, r.orientation_error) <= 1e-6
                and bool(np.all(r.limit_margins >= 0.0)))
        ok += good
        straight += good and r.strategy == 'straight_line'
        if not good:
            failures[r.code.name] += 1
        if (i + 1) % 250 == 0:
            progress(f'{arm.name}: {i + 1}/{count} targets, {ok} reached')
    times, line_times = np.array(times) * 1e3, np.array(line_times) * 1e3
    return {'arm': arm.name, 'targets': count, 'seed': seed, 'reached_share': ok / count,
            'by_straight_line': straight, 'by_joint_space_fallback': ok - straight,
            'failures': dict(failures), 'straight_line_alone': dict(line_codes),
            'median_ms': float(np.median(times)), 'p95_ms': float(np.percentile(times, 95)),
            'max_ms': float(times.max()), 'p95_cpu_ms': float(np.percentile(cpu_times, 95) * 1e3),
            'straight_line_median_ms': float(np.median(line_times)),
            'straight_line_p95_ms': float(np.percentile(line_times, 95))}


def jerk_bench(arm, number, repeat, jerk=50.0, period=0.01):
    """One period of each jerk-limited profile as a tick calls it, us: from rates of 0.1 rad/s toward 0.5, and
    from rest 0.05 rad behind a reference moving at 0.2 rad/s (a new profile each call: the costlier case)."""
    n, q = arm.n, arm.default_positions
    accelerations = np.where(np.isfinite(arm.acceleration_limits), arm.acceleration_limits, 10.0)
    jerks, rates, acceleration = np.full(n, jerk), np.full(n, 0.1), np.zeros(n)
    velocity = JerkLimitedRates(n)
    tracking = JerkLimitedTracking(n)
    return {'arm': arm.name, 'joints': n,
            'rates_us': per_call(lambda: velocity.next(rates, acceleration, np.full(n, 0.5), accelerations, jerks,
                                                       period), number, repeat, 1e6),
            'tracking_us': per_call(lambda: tracking.next(q, rates, acceleration, q + 0.05, np.full(n, 0.2),
                                                          arm.velocity_limits, accelerations, jerks, period, period),
                                    number, repeat, 1e6)}


def collision_bench(arm, number, repeat, obstacles=10, seed=5):
    """A tick's collision work on `arm` with `obstacles` primitives, and coal's distances of the same pairs, us."""
    import coal  # requirements/dev.txt
    sys.path.insert(0, str(ROOT / 'test'))
    import coal_reference  # the same geometry in coal, as the tests judge with it
    rotations, origins = chain_frames(arm, arm.default_positions)
    primitives, poses = scatter(arm, obstacles, seed)
    check = CollisionCheck(arm)
    check.scene(obstacles_from(arm, 'bench', '', primitives, poses)[0])
    settings = ServoSettings(arm.velocity_limits, acceleration_limits=arm.acceleration_limits)
    ticks = iter(range(10 ** 9))
    state = lambda: TickState(arm.default_positions, float(next(ticks)), 0.0, 0.01, settings)  # noqa: E731
    near = check.near(state())
    avoid, slow = AvoidCollisions(arm, check), SlowForCollisions(check)
    rates = np.linalg.lstsq(near.rates[near.closest:near.closest + 1], [-0.5], rcond=None)[0]  # closing on the nearest

    def stages():
        now = state()
        slow(now, avoid(now, rates).rates)

    pairs = coal_reference.model_pairs(check.model, check.model.scene_arrays.obstacles,
                                       coal_reference.world_capsules(arm, rotations, origins))
    request, result = coal.DistanceRequest(), coal.DistanceResult()  # its defaults, as pinocchio calls it

    def coal_distances():
        for first, second in pairs:
            coal_reference.distance(first, second, request, result)

    return {'arm': arm.name, 'pairs': len(pairs), 'near': len(near.rows),
            'check_us': per_call(lambda: check.near(state()), number, repeat, 1e6),
            'stages_us': per_call(stages, number, repeat, 1e6),
            'coal_us': per_call(coal_distances, number // 10, repeat, 1e6), 'coal_version': coal.__version__}


def path_check_bench(arm, start, target, repeat, obstacles=10, seed=5):
    """The collision check of a goal move's plan from `start` to `target` among `obstacles` primitives, ms."""
    path = goal_move(arm, start, target, 80, GRADED).positions
    check = CollisionCheck(arm)
    check.scene(obstacles_from(arm, 'bench', '', *scatter(arm, obstacles, seed))[0])
    clearance = RRL_NODE['collision_halt_distance'].default
    configurations = sum(segment_configurations(a, b, 0.01) for a, b in zip(path[:-1], path[1:]))
    return {'arm': arm.name, 'rows': len(path), 'configurations': configurations,
            'contact': path_contact(check.model, path, clearance),
            'time_ms': per_call(lambda: path_contact(check.model, path, clearance), 3, repeat, 1e3)}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--targets', type=int, default=1000, help='reach-quality targets per arm')
    parser.add_argument('--repeat', type=int, default=25, help='timing runs per figure')
    add_json_option(parser, 'core')
    args = parser.parse_args()
    krpm4, fig4, panda = (load_arm(CONFIG / f) for f in ('krpm4.yaml', 'krpm4_fig4.yaml', 'panda.yaml'))
    panda_start = panda.default_positions
    panda_target = forward_kinematics(panda, panda_start + np.array([1.0, 0.4, 0.0, 0.8, 0.0, 0.5, 0.0]))

    print('1. one RRL step (FK + J + graded weights + eq. 8), us per call: median [min, max]')
    steps = [step_bench(arm, 2000, args.repeat) for arm in (krpm4, panda)]
    print_table(['arm', 'joints', 'krpm_ros us', 'with the hard reach limits us', 'joints held at limits us',
                 'limits + the 3 null-space objectives us', 'pinocchio J + numpy solve us', 'rates agree to'], [
        [s['arm'], s['joints'], spread(s['krpm_ros_us']), spread(s['with_hard_limits_us']),
         f"{spread(s['joints_held_us'])} ({s['joints_held']} held)", spread(s['with_objectives_us']),
         s['pinocchio_us'] if isinstance(s['pinocchio_us'], str) else
         f"{spread(s['pinocchio_us'])} (pinocchio {s['pinocchio_version']})",
         '' if isinstance(s['pinocchio_us'], str) else f"{s['max_rate_difference']:.1e}"] for s in steps])

    print('2. goal move (s = 80 + NR trim, graded), ms per call: median [min, max]')
    moves = [goal_move_bench(fig4, np.radians([90.0, 0.0, -90.0, 0.0]), planar_pose(3.0, 0.0, 0.0), 20, args.repeat),
             goal_move_bench(panda, panda_start, panda_target, 20, args.repeat)]
    print_table(['arm', 'maneuver', 'ms', 'code', 'NR iterations'],
                [[m['arm'], m['maneuver'], spread(m['time_ms']), m['code'], m['nr_iterations']] for m in moves])

    print(f'3. reach quality, {args.targets} random targets per arm (seed 2026), rrl_node defaults: reached = within '
          f'1e-6 m / 1e-6 rad inside the limits; times with the joint-space fallback, and of the paper\'s straight '
          f'line alone')
    reach = [reach_bench(arm, args.targets) for arm in (krpm4, *real_arms())]
    print_table(['arm', 'reached', 'straight line + fallback', 'failures', 'median ms', 'p95 ms', 'max ms',
                 'p95 CPU ms', f'p95 <= {FALLBACK_P95_TARGET_MS:.0f} ms', 'straight line alone',
                 'its median / p95 ms'], [
        [r['arm'], f"{100 * r['reached_share']:.1f}%", f"{r['by_straight_line']} + {r['by_joint_space_fallback']}",
         r['failures'] or 'none', f"{r['median_ms']:.2f}", f"{r['p95_ms']:.2f}", f"{r['max_ms']:.1f}",
         f"{r['p95_cpu_ms']:.2f}", 'met' if r['p95_ms'] <= FALLBACK_P95_TARGET_MS else 'NOT met',
         ', '.join(f'{k} {v}' for k, v in r['straight_line_alone'].items()),
         f"{r['straight_line_median_ms']:.2f} / {r['straight_line_p95_ms']:.2f}"] for r in reach])

    print('4. a tick\'s jerk-limited profile (ruckig, 50 rad/s^3), us per call: median [min, max]')
    jerks = [jerk_bench(arm, 500, args.repeat) for arm in (krpm4, panda)]
    print_table(['arm', 'joints', 'servo rates (JerkLimitedRates) us', 'plan tracking (JerkLimitedTracking) us'],
                [[j['arm'], j['joints'], spread(j['rates_us']), spread(j['tracking_us'])] for j in jerks])

    print('5. a tick\'s collision stages, us per call: median [min, max]')
    collisions = [collision_bench(panda, 1000, args.repeat)]
    print_table(['arm', 'pairs', 'near', 'check every pair us', 'both stages, one near us',
                 'coal: every pair\'s distance us', 'check faster than coal'],
                [[c['arm'], c['pairs'], c['near'], spread(c['check_us']), spread(c['stages_us']),
                  f"{spread(c['coal_us'])} (coal {c['coal_version']})",
                  f"{c['coal_us']['median'] / c['check_us']['median']:.1f}x"] for c in collisions])

    print('6. a move_to\'s path checked for collisions (the plan, or the path ahead at a scene change), ms per '
          'call: median [min, max]')
    paths = [path_check_bench(panda, panda_start, panda_target, args.repeat)]
    print_table(['arm', 'plan rows', 'configurations checked', 'contact', 'ms', 'us per configuration'],
                [[c['arm'], c['rows'], c['configurations'], c['contact'] or 'none', spread(c['time_ms']),
                  f"{1e3 * c['time_ms']['median'] / c['configurations']:.1f}"] for c in paths])

    write_json(args.json, {'benchmark': 'core', 'numpy': np.__version__, 'numba': numba.__version__,
                           'rrl_step': steps, 'goal_move': moves, 'reach': reach, 'jerk': jerks,
                           'collisions': collisions, 'path_checks': paths})


if __name__ == '__main__':
    main()
