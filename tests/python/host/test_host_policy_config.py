# SPDX-License-Identifier: MIT
"""The w_o policy (steps, clamping, repeated swipes) and the TOML config."""

from __future__ import annotations

import pytest

from swipenav_host import config as config_mod
from swipenav_host.config import ConfigError, DaemonConfig, PolicyConfig
from swipenav_host.policy import WoPolicy
from swipenav_host.swipe import LEFT, RIGHT


def test_additive_steps_up_and_down():
    p = WoPolicy(PolicyConfig(initial=1.0, step=0.2))
    assert p.apply(RIGHT).value == 1.2
    assert p.apply(RIGHT).value == 1.4
    assert p.apply(LEFT).value == 1.2
    c = p.apply(LEFT)
    assert (c.previous, c.value, c.changed, c.clamped) == (1.2, 1.0, True, False)


def test_repeated_swipes_clamp_at_the_range_and_stop_changing():
    p = WoPolicy(PolicyConfig(initial=1.0, step=0.3, minimum=0.2, maximum=2.0))
    values = [p.apply(RIGHT).value for _ in range(6)]
    assert values == [1.3, 1.6, 1.9, 2.0, 2.0, 2.0]
    last = p.apply(RIGHT)
    assert last.clamped and not last.changed
    values = [p.apply(LEFT).value for _ in range(8)]
    assert values == [1.7, 1.4, 1.1, 0.8, 0.5, 0.2, 0.2, 0.2]


def test_many_small_additive_steps_do_not_drift():
    p = WoPolicy(PolicyConfig(initial=0.0, step=0.1, minimum=0.0, maximum=50.0))
    for _ in range(100):
        p.apply(RIGHT)
    assert p.value == 10.0
    for _ in range(100):
        p.apply(LEFT)
    assert p.value == 0.0


def test_multiplicative_steps_and_clamp():
    p = WoPolicy(PolicyConfig(mode="multiplicative", initial=1.0, factor=2.0, minimum=0.1, maximum=5.0))
    assert [p.apply(RIGHT).value for _ in range(4)] == [2.0, 4.0, 5.0, 5.0]
    assert [p.apply(LEFT).value for _ in range(7)] == [2.5, 1.25, 0.625, 0.312, 0.156, 0.1, 0.1]


def test_values_are_on_the_dbc_resolution():
    p = WoPolicy(PolicyConfig(mode="multiplicative", initial=1.0, factor=1.1, maximum=50.0))
    for _ in range(30):
        v = p.apply(RIGHT).value
        assert abs(v * 1000 - round(v * 1000)) < 1e-9


def test_toml_config_overrides_defaults(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('[policy]\nmode = "multiplicative"\nfactor = 1.5\ninitial = 2\n[detector]\nv_min = 200\n'
                 '[capture]\ncamera = 2\nmirror = true\n[can]\nnode = 4\n')
    cfg = config_mod.load(f)
    assert cfg.policy.mode == "multiplicative" and cfg.policy.factor == 1.5 and cfg.policy.initial == 2.0
    assert cfg.detector.v_min == 200 and cfg.capture.camera == "2" and cfg.capture.mirror is True
    assert cfg.can.node == 4 and cfg.swipe == DaemonConfig().swipe


def test_to_toml_round_trips(tmp_path):
    cfg = DaemonConfig()
    cfg.policy.step = 0.05
    cfg.capture.camera = "/dev/video2"
    f = tmp_path / "all.toml"
    f.write_text(config_mod.to_toml(cfg))
    assert config_mod.load(f) == cfg


@pytest.mark.parametrize("text,names", [
    ("[policy]\nstep = -0.1\n", "policy.step"),
    ("[policy]\nminimum = 2.0\nmaximum = 1.0\n", "policy.maximum"),
    ("[policy]\nmaximum = 80.0\n", "policy.maximum"),
    ("[policy]\ninitial = 9.0\n", "policy.initial"),
    ('[policy]\nmode = "exponential"\n', "policy.mode"),
    ("[detector]\nv_min = 300\n", "detector.v_min"),
    ('[detector]\nv_min = "bright"\n', "detector.v_min"),
    ("[swipe]\nmin_speed = 0\n", "swipe.min_speed"),
    ("[can]\nnode = 64\n", "can.node"),
    ("[can]\nheartbeat_hz = 0.5\n", "can.heartbeat_hz"),
    ("[swipe]\nspeed = 1\n", "swipe.speed"),
    ("[camera]\nindex = 0\n", "[camera]"),
])
def test_invalid_values_name_the_key_and_the_expected_form(tmp_path, text, names):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ConfigError) as e:
        config_mod.load(f)
    msg = str(e.value)
    assert names in msg and "expected" in msg and "\n" not in msg
