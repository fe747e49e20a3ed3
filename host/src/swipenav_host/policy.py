# SPDX-License-Identifier: MIT
"""Where swipes become commands.

* w_o (paper Figure 4): a right swipe raises the repulsive weight w_o of
  eq. (10), a left swipe lowers it, by a configured step (additive) or factor
  (multiplicative), clamped to [minimum, maximum]; sent as SetWeights.
* The clearance target (auto mode, docs/navigation.md section 8): the robot
  sets w_o itself, and a swipe moves the body clearance it holds instead:
  right farther, left closer, by clearance_step, clamped to
  [clearance_min, clearance_max] (clearance_min: the robot's clearance margin,
  below which it rejects a target); sent as SetNavParams with only
  set_clearance_target. The robot is the authority on the target: the
  daemon starts each step from the one its NavStatus reports.

Which of the two a swipe steers (`steering`): policy.steer "w_o" or "target"
forces one; "robot" follows the robot's Status.follow_mode (the target in
auto, w_o in every other mode and while the mode is not known).

Values are rounded to the DBC's resolution (0.001 for both) so what the
daemon reports is exactly what the robot can apply.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from .config import DBC_TARGET_RESOLUTION, DBC_W_O_RESOLUTION, PolicyConfig
from .swipe import LEFT, RIGHT

W_O = "w_o"
TARGET = "clearance_target"
AUTO_MODE = "auto"  # Status.follow_mode in which the robot sets w_o itself


def quantise(w: float) -> float:
    return round(round(w / DBC_W_O_RESOLUTION) * DBC_W_O_RESOLUTION, 3)


def quantise_target(c: float) -> float:
    return round(round(c / DBC_TARGET_RESOLUTION) * DBC_TARGET_RESOLUTION, 3)


def steering(steer: str, robot_follow_mode: Optional[str]) -> str:
    """W_O or TARGET: what a swipe changes, for policy.steer and the robot's
    Status.follow_mode (None: no Status yet)."""
    if steer == "w_o":
        return W_O
    if steer == "target":
        return TARGET
    if steer != "robot":
        raise ValueError(f"policy.steer must be 'robot', 'w_o' or 'target', got {steer!r}")
    return TARGET if robot_follow_mode == AUTO_MODE else W_O


@dataclass(frozen=True)
class Change:
    previous: float
    value: float
    clamped: bool  # the step hit minimum or maximum

    @property
    def changed(self) -> bool:
        return self.value != self.previous


def _direction(direction: str) -> int:
    if direction == RIGHT:
        return 1
    if direction == LEFT:
        return -1
    raise ValueError(f"swipe direction must be {RIGHT!r} or {LEFT!r}, got {direction!r}")


class WoPolicy:
    def __init__(self, cfg: PolicyConfig) -> None:
        self.cfg = cfg
        self.value = quantise(min(max(cfg.initial, cfg.minimum), cfg.maximum))

    def apply(self, direction: str) -> Change:
        """The new w_o after a swipe in direction (RIGHT raises, LEFT lowers)."""
        cfg = self.cfg
        w = self.value
        sign = _direction(direction)
        if cfg.mode == "additive":
            target = w + sign * cfg.step
        else:
            target = w * cfg.factor if sign > 0 else w / cfg.factor
        clamped = not (cfg.minimum <= target <= cfg.maximum)
        target = min(max(target, cfg.minimum), cfg.maximum)
        new = quantise(target)
        if cfg.mode == "multiplicative" and new == w and not clamped:
            # a factor so close to 1 that the DBC resolution swallows it:
            # move by one resolution step so a swipe is never lost
            new = quantise(w + sign * DBC_W_O_RESOLUTION)
            new = min(max(new, cfg.minimum), cfg.maximum)
        change = Change(previous=w, value=new, clamped=clamped)
        self.value = new
        return change


class TargetPolicy:
    """The clearance target c* of auto mode: right farther, left closer."""

    def __init__(self, cfg: PolicyConfig) -> None:
        self.cfg = cfg
        # until the robot reports its own (NavStatus.clearance_target)
        self.value = quantise_target(min(max(cfg.clearance_initial, cfg.clearance_min), cfg.clearance_max))
        self.from_robot = False

    def apply(self, direction: str) -> Change:
        """The new target after a swipe (RIGHT: farther from obstacles)."""
        cfg = self.cfg
        c = self.value
        want = c + _direction(direction) * cfg.clearance_step
        clamped = not (cfg.clearance_min <= want <= cfg.clearance_max)
        new = quantise_target(min(max(want, cfg.clearance_min), cfg.clearance_max))
        change = Change(previous=c, value=new, clamped=clamped)
        self.value = new
        return change

    def adopt(self, robot_target: float) -> bool:
        """Take the target the robot reports as the base of the next step
        (it may have been set by robotctl, or a send of ours was rejected).
        True when that changed the daemon's value."""
        v = quantise_target(robot_target)
        changed = v != self.value
        self.value = v
        self.from_robot = True
        return changed
