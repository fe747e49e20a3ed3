"""The w_o policy (paper Figure 4): a right swipe raises the repulsive weight
w_o of eq. (10), a left swipe lowers it, by a configured step (additive) or
factor (multiplicative), clamped to [minimum, maximum].

Values are rounded to the DBC's resolution of SetWeights.w_o (0.001) so the
w_o the daemon reports is exactly the one the robot can apply.
"""

from __future__ import annotations

from dataclasses import dataclass

from .config import DBC_W_O_RESOLUTION, PolicyConfig
from .swipe import LEFT, RIGHT


def quantise(w: float) -> float:
    return round(round(w / DBC_W_O_RESOLUTION) * DBC_W_O_RESOLUTION, 3)


@dataclass(frozen=True)
class Change:
    previous: float
    value: float
    clamped: bool  # the step hit minimum or maximum

    @property
    def changed(self) -> bool:
        return self.value != self.previous


class WoPolicy:
    def __init__(self, cfg: PolicyConfig) -> None:
        self.cfg = cfg
        self.value = quantise(min(max(cfg.initial, cfg.minimum), cfg.maximum))

    def apply(self, direction: str) -> Change:
        """The new w_o after a swipe in direction (RIGHT raises, LEFT lowers)."""
        cfg = self.cfg
        w = self.value
        if direction == RIGHT:
            target = w + cfg.step if cfg.mode == "additive" else w * cfg.factor
        elif direction == LEFT:
            target = w - cfg.step if cfg.mode == "additive" else w / cfg.factor
        else:
            raise ValueError(f"swipe direction must be {RIGHT!r} or {LEFT!r}, got {direction!r}")
        clamped = not (cfg.minimum <= target <= cfg.maximum)
        target = min(max(target, cfg.minimum), cfg.maximum)
        new = quantise(target)
        if cfg.mode == "multiplicative" and new == w and not clamped:
            # a factor so close to 1 that the DBC resolution swallows it:
            # move by one resolution step so a swipe is never lost
            new = quantise(w + (DBC_W_O_RESOLUTION if direction == RIGHT else -DBC_W_O_RESOLUTION))
            new = min(max(new, cfg.minimum), cfg.maximum)
        change = Change(previous=w, value=new, clamped=clamped)
        self.value = new
        return change
