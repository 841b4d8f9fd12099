"""What a rate stage of the pipeline (core/pipeline.py) takes and gives: the tick's state in, rates and a Step out."""

from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from krpm_ros.core.servo import ServoSettings
from krpm_ros.core.status import Code


@dataclass(frozen=True)
class TickState:
    """What the stages of one tick may read; read-only.

    q: (n,) the latest measured joint angles, rad (None before the first joint_states).
    tick: the loop's monotonic clock, s.  now: the node's clock, s.  period: 1 / rate, s.
    settings: the servo's limits.  halt_messages: rrl_node's parameter (CommandShaper).
    moving: a twist, pose, jog or move_to drives the arm.  execution: the executing move_to or None.
    at_once: the servo stopped the arm with no ramp (the arm is lost, or its rates were not finite).
    previous: (n,) the rates the last tick sent in the end (zeros after a reset or a stop at once): what
    a limit on their change starts from.  dt: s since the last tick, at most a period (a late tick allows
    no bigger step).  elapsed: s since the last tick, as late as it came (a jerk-limited profile runs in
    time: the arm ran the last rates that long); a period after a reset.  All three are the Pipeline's
    (Pipeline.since_last).
    """

    q: np.ndarray | None
    tick: float
    now: float
    period: float
    settings: ServoSettings
    halt_messages: int = 0
    moving: bool = False
    execution: object = None
    at_once: bool = False
    previous: np.ndarray | None = None
    dt: float = 0.0
    elapsed: float = 0.0


class Step(NamedTuple):
    """What a rate stage made of the rates: the rates on, a note for ~/status ('' when it changed nothing),
    a refusal for the log as an error ('' when none) and the status code it calls for (None: the servo's)."""

    rates: np.ndarray
    note: str = ''
    refused: str = ''
    code: Code | None = None


class RateStage(Protocol):
    def __call__(self, state: TickState, rates: np.ndarray) -> Step: ...

    def reset(self) -> None: ...
