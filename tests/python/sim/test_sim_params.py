# SPDX-License-Identifier: MIT
"""The reference model reads the firmware's parameters from robot_config.h:
the parser evaluates its constant forms like the C compiler, and a renamed or
unreadable macro fails loudly, naming it."""

from __future__ import annotations

from pathlib import Path

import pytest

from swipenav_sim.errors import SimInputError
from swipenav_sim.params import (DEFAULT_CONFIG_HEADER, DEFAULT_PLANT_FILE, load_plant,
                                 parse_header_defines)
from swipenav_sim.reference import CONFIG_DEFINES, FirmwareConfig


def header(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "robot_config.h"
    p.write_text(text)
    (tmp_path / "odometry.h").write_text("#define ODOMETRY_SPEED_WINDOW 8u\n")
    return p


def test_fixed_point_forms_round_like_the_c_macros(tmp_path: Path) -> None:
    p = header(tmp_path, """
#define ROBOT_FX_RATIO(num, den) ((fx_t)((((int64_t)(num) * 65536) + ((int64_t)(den) / 2)) / (int64_t)(den)))
#define A ROBOT_FX_RATIO(2, 10)     /* 0.2 */
#define B FX_CONST(0.4)
#define C ((uint16_t)10u)
#define D (A_LINES * 4u * GEAR)
#define A_LINES 512u
#define E FOLLOW_PRACTICAL
#define F B
#define G some_function(3)
""")
    d = parse_header_defines(p)
    # (2 * 65536 + 5) / 10 = 13107 (C integer division)
    assert d.get("A").fixed_point and d.get("A").raw == 13107 and d.get("A").fx == 13107 / 65536
    assert d.get("B").raw == int(0.4 * 65536 + 0.5) == 26214
    assert d.get("C").value == 10 and not d.get("C").fixed_point
    assert d.get("E").value == 2
    assert d.get("F").raw == 26214
    with pytest.raises(SimInputError, match="D: value .* has a form the reference model cannot read"):
        d.get("D")  # A_LINES is defined after D: the C preprocessor would accept it, we refuse loudly
    with pytest.raises(SimInputError, match="G: value 'some_function\\(3\\)' has a form"):
        d.get("G")
    with pytest.raises(SimInputError, match="NOPE: not defined; the reference model needs it"):
        d.get("NOPE")


def test_the_real_header_defines_every_parameter_the_reference_needs() -> None:
    cfg = FirmwareConfig.from_header(DEFAULT_CONFIG_HEADER)
    defs = parse_header_defines(DEFAULT_CONFIG_HEADER)
    for attr, macro in CONFIG_DEFINES.items():
        assert getattr(cfg, attr) == pytest.approx(defs.get(macro).fx), macro
    # the brief's firmware defaults (NOTES section 3)
    assert cfg.planner_divider == 10
    assert cfg.w_g == pytest.approx(40.0) and cfg.w_o == pytest.approx(1.0)
    assert cfg.k_q == pytest.approx(0.4, abs=2e-5) and cfg.k_phi == pytest.approx(0.2, abs=2e-5)
    assert cfg.goal_tolerance == pytest.approx(0.02, abs=2e-5)
    assert cfg.default_follow_mode == 1


def test_a_renamed_macro_breaks_the_reference_loudly(tmp_path: Path) -> None:
    text = DEFAULT_CONFIG_HEADER.read_text().replace("ROBOT_CFG_K_PHI ", "ROBOT_CFG_KPHI ")
    p = header(tmp_path, text)
    with pytest.raises(SimInputError, match="ROBOT_CFG_K_PHI: not defined"):
        FirmwareConfig.from_header(p)


def test_plant_file_loads_with_overrides_and_rejects_unknown_keys() -> None:
    p = load_plant(DEFAULT_PLANT_FILE)
    assert (p.mass, p.r, p.wheel_base, p.n) == (2.0, 0.05, 0.3, 30.0)
    q = load_plant(DEFAULT_PLANT_FILE, {"mass_kg": 3.0})
    assert q.mass == 3.0
    with pytest.raises(SimInputError, match="plant override mass: unknown key"):
        load_plant(DEFAULT_PLANT_FILE, {"mass": 3.0})
