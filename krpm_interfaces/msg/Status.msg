# What rrl_node is doing, published on ~/status once per status period.
# Arrays are in the order of joint_names (the arm file's order).

# Status and result codes, shared by this message and MoveTo.srv.
uint8 OK = 0                 # all well / target reached
uint8 NOT_CONVERGED = 1      # Newton-Raphson trim did not reach the tolerance within its iteration cap
uint8 OUT_OF_REACH = 2       # the target hand state is outside the arm's workspace
uint8 SINGULAR = 3           # J A^-1 J^T is ill-conditioned beyond singularity_threshold
uint8 LIMIT_VIOLATED = 4     # a joint would pass a reach limit that was required to hold
uint8 BUSY = 5               # a move_to is already executing
uint8 INVALID_REQUEST = 6    # a request or command field is malformed (see message)
uint8 NO_JOINT_STATE = 7     # no usable joint_states received yet
uint8 STALE_JOINT_STATE = 8  # the last joint state is older than joint_state_timeout: zero velocity sent
uint8 STALE_COMMAND = 9      # a twist/pose stream stopped (older than command_timeout): zero velocity, said once, then idle
uint8 ABORTED = 10           # an executing move was stopped (~/stop, ~/pause, arm lost, new command)
uint8 EXECUTION_FAILED = 11  # execution ended without the hand at the target within tolerance
uint8 VELOCITY_LIMITED = 12  # rates were scaled down uniformly to the joint velocity limits
uint8 BAD_INPUT = 13         # an incoming message was rejected (counted in bad_messages)
uint8 NEAR_SINGULAR = 14     # nearing a singular configuration: slowed to a stop (damping 0) or damped (damping > 0)
uint8 SLOW_LOOP = 15         # the control loop ran below 90% of its rate over the last second (CPU overloaded)
uint8 PAUSED = 16            # ~/pause is on: nothing published, move_to refused
uint8 JOINT_BOUND = 17       # a joint reached its reach limit and is held there, the others do what they can (message names it)
uint8 DECELERATE_FOR_COLLISION = 18  # closing on a collision inside a proximity threshold: slowed (message names the pair)
uint8 HALT_FOR_COLLISION = 19        # at collision_halt_distance: the motion that closes the gap is halted (message names the pair)
uint8 IN_COLLISION = 20              # a move_to plan passes nearer than collision_halt_distance to a collision: not executed (message names the pair)

# Modes.
uint8 MODE_IDLE = 0          # no command: zero velocity
uint8 MODE_TWIST = 1         # servoing a hand velocity from ~/twist_cmd
uint8 MODE_POSE = 2          # servoing toward a hand target from ~/pose_cmd
uint8 MODE_TRAJECTORY = 3    # executing a move_to trajectory
uint8 MODE_PAUSED = 4        # paused by ~/pause: nothing published
uint8 MODE_JOINT_JOG = 5     # jogging joints from ~/joint_jog

std_msgs/Header header       # stamp of this status, frame_id = the arm's base frame
uint8 mode                   # one of MODE_*
uint8 code                   # one of the codes above; OK when nothing is wrong
string message               # human-readable explanation of code
string algorithm             # weighting algorithm in use: none | tolerance | tolerance_release | graded
string[] joint_names         # joints, in command order
float64[] weights            # diagonal of the weighting matrix A (>= 1 for the avoidance algorithms)
float64[] limit_margins      # rad, distance of each joint to its nearer reach limit (negative: past it)
float64[] velocities         # rad/s, the joint rates last commanded
float64 condition            # condition number of J A^-1 J^T at the last step (inf when singular)
float64 scale                # uniform factor applied to keep within velocity limits (1 = none)
float64 loop_rate            # Hz, achieved control loop rate
uint64 bad_messages          # incoming messages rejected since start (bad joint states, twists, poses)
