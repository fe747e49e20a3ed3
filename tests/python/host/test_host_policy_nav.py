# SPDX-License-Identifier: MIT
"""The clearance-target policy of auto mode (steps, clamping, the DBC's
resolution, adopting the robot's value), what a swipe steers, and the
[policy] keys that configure it."""

from __future__ import annotations

import pytest

from swipenav_host import config as config_mod
from swipenav_host.config import ConfigError, PolicyConfig
from swipenav_host.policy import TARGET, W_O, TargetPolicy, steering
from swipenav_host.swipe import LEFT, RIGHT


def test_right_is_farther_left_is_closer():
    p = TargetPolicy(PolicyConfig(clearance_initial=0.1, clearance_step=0.02))
    assert [p.apply(RIGHT).value for _ in range(3)] == [0.12, 0.14, 0.16]
    c = p.apply(LEFT)
    assert (c.previous, c.value, c.changed, c.clamped) == (0.16, 0.14, True, False)


def test_clamped_to_the_margin_and_the_dbc_maximum():
    p = TargetPolicy(PolicyConfig(clearance_initial=0.1, clearance_step=0.03, clearance_min=0.05))
    assert [p.apply(LEFT).value for _ in range(3)] == [0.07, 0.05, 0.05]
    last = p.apply(LEFT)
    assert last.clamped and not last.changed
    p = TargetPolicy(PolicyConfig(clearance_initial=1.9, clearance_step=0.25))
    assert [p.apply(RIGHT).value for _ in range(2)] == [2.0, 2.0]


def test_many_steps_stay_on_the_dbc_resolution():
    p = TargetPolicy(PolicyConfig(clearance_initial=0.05, clearance_step=0.0123, clearance_min=0.0))
    for _ in range(100):
        v = p.apply(RIGHT).value
        assert abs(v * 1000 - round(v * 1000)) < 1e-9
    for _ in range(200):
        p.apply(LEFT)
    assert p.value == 0.0


def test_adopting_the_robots_target_makes_it_the_base():
    p = TargetPolicy(PolicyConfig(clearance_initial=0.1, clearance_step=0.02))
    assert p.adopt(0.3004) is True and p.value == 0.3 and p.from_robot
    assert p.adopt(0.3) is False
    assert p.apply(LEFT).value == 0.28


@pytest.mark.parametrize("steer,mode,want", [
    ("robot", "auto", TARGET), ("robot", "robust", W_O), ("robot", "paper", W_O), ("robot", None, W_O),
    ("w_o", "auto", W_O), ("target", "paper", TARGET), ("target", None, TARGET),
])
def test_what_a_swipe_steers(steer, mode, want):
    assert steering(steer, mode) == want


def test_policy_keys_from_toml(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('[policy]\nsteer = "target"\nclearance_step = 0.05\nclearance_min = 0.08\nclearance_max = 1.5\n'
                 "clearance_initial = 0.2\n")
    p = config_mod.load(f).policy
    assert (p.steer, p.clearance_step, p.clearance_min, p.clearance_max, p.clearance_initial) == \
        ("target", 0.05, 0.08, 1.5, 0.2)
    assert config_mod.load(None).policy.steer == "robot"


def test_example_config_loads():
    from pathlib import Path

    cfg = config_mod.load(Path(__file__).resolve().parents[3] / "host" / "gesture-daemon.example.toml")
    assert cfg.policy.steer == "robot" and cfg.policy.clearance_step == 0.03


@pytest.mark.parametrize("text,key", [
    ('[policy]\nsteer = "clearance"\n', "policy.steer"),
    ("[policy]\nsteer = 1\n", "policy.steer"),
    ("[policy]\nclearance_step = 0\n", "policy.clearance_step"),
    ("[policy]\nclearance_step = 1.5\n", "policy.clearance_step"),
    ('[policy]\nclearance_step = "big"\n', "policy.clearance_step"),
    ("[policy]\nclearance_min = -0.01\n", "policy.clearance_min"),
    ("[policy]\nclearance_min = 2.0\n", "policy.clearance_min"),
    ("[policy]\nclearance_max = 2.5\n", "policy.clearance_max"),
    ("[policy]\nclearance_min = 0.5\nclearance_max = 0.4\nclearance_initial = 0.45\n", "policy.clearance_max"),
    ("[policy]\nclearance_initial = 0.01\n", "policy.clearance_initial"),
    ("[policy]\nclearance = 0.1\n", "policy.clearance"),
])
def test_invalid_policy_keys_name_the_key_and_the_expected_form(tmp_path, text, key):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ConfigError) as e:
        config_mod.load(f)
    msg = str(e.value)
    assert key in msg and "expected" in msg and "\n" not in msg
