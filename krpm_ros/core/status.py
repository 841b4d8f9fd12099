"""Status and result codes: the numbers of krpm_interfaces/msg/Status (a test keeps them equal)."""

from enum import IntEnum


class Code(IntEnum):
    """Why a goal move or a control step ended as it did."""

    OK = 0
    NOT_CONVERGED = 1
    OUT_OF_REACH = 2
    SINGULAR = 3
    LIMIT_VIOLATED = 4
    BUSY = 5
    INVALID_REQUEST = 6
    NO_JOINT_STATE = 7
    STALE_JOINT_STATE = 8
    STALE_COMMAND = 9
    ABORTED = 10
    EXECUTION_FAILED = 11
    VELOCITY_LIMITED = 12
    BAD_INPUT = 13
    NEAR_SINGULAR = 14
    SLOW_LOOP = 15
    PAUSED = 16
    JOINT_BOUND = 17
    DECELERATE_FOR_COLLISION = 18
    HALT_FOR_COLLISION = 19
    IN_COLLISION = 20
