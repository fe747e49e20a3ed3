/* SPDX-License-Identifier: MIT */
/*
 * robot_config.h - every default parameter of the firmware core, with its
 * unit and where the value comes from. robot_config_default() (robot.c)
 * copies these into a robot_config_t; a port or the SIL may override fields
 * before robot_init(), which validates them.
 *
 * Values are written as exact integer ratios (ROBOT_FX_RATIO) so that no
 * floating-point constant appears anywhere in the core, not even folded.
 *
 * Sources: "paper" = Nakazawa et al. (the paper this project implements),
 * "NOTES 3" = design NOTES.md section 3 (the parameter set reproducing the
 * paper's Figure 5 claim).
 */
#ifndef SWIPENAV_ROBOT_CONFIG_H
#define SWIPENAV_ROBOT_CONFIG_H

#include <stdint.h>

#include "fx.h"

/* round(num / den) in Q16.16 for num >= 0, den > 0 (integer constant expr). */
#define ROBOT_FX_RATIO(num, den) \
    ((fx_t)((((int64_t)(num) * 65536) + ((int64_t)(den) / 2)) / (int64_t)(den)))

/* ---- CAN */
#define ROBOT_CFG_NODE_ID 0u                      /* 0..63; upper 6 bits of the CAN id */

/* ---- geometry (NOTES 3 plant; paper Figure 1 symbols r, L) */
#define ROBOT_CFG_WHEEL_RADIUS_M ROBOT_FX_RATIO(5, 100)  /* r = 0.05 m */
#define ROBOT_CFG_WHEEL_BASE_M ROBOT_FX_RATIO(3, 10)     /* L = 0.3 m */
/* 512-line quadrature encoder on the motor shaft, x4 decoding, gear n = 30:
 * 512 * 4 * 30 = 61440 counts per wheel revolution (1 count = 0.102 mrad). */
#define ROBOT_CFG_ENCODER_LINES 512u
#define ROBOT_CFG_ENCODER_GEAR_RATIO 30u
#define ROBOT_CFG_ENCODER_COUNTS_PER_WHEEL_REV (ROBOT_CFG_ENCODER_LINES * 4u * ROBOT_CFG_ENCODER_GEAR_RATIO)
#define ROBOT_CFG_SUPPLY_VOLTAGE_V ROBOT_FX_RATIO(12, 1) /* 12 V, NOTES 3 */

/* ---- wheel PI, 1 kHz (wheel_pi.c). Plant: paper eq. (3) with the mass
 * matrix corrected per NOTES 2, NOTES 3 values:
 *   diag  d = M r^2/4 + I r^2/L^2 + J = 3.639e-3 kg m^2
 *   off   o = M r^2/4 - I r^2/L^2     = -1.389e-4 kg m^2
 *   damping c = n^2 K_b K_t / R_m = 0.045 N m s, input b = n K_t / R_m = 0.15 N m/V
 * Both wheels together (v) see d + o = 3.500e-3: tau_v = 77.8 ms; the
 * difference (omega) sees d - o = 3.778e-3: tau_w = 84.0 ms. DC gain
 * b / c = 3.33 rad/s per V (40 rad/s at 12 V = u / (n K_b), NOTES 2).
 * Design: PI zero on the v-mode pole (K_i / K_p = 12.5 1/s ~ 1/tau_v),
 * crossover K_p b / (d + o) = 51 rad/s (20 ms closed-loop time constant):
 * K_p = 1.2 V/(rad/s), K_i = 15 V/rad. A cruise step 0 -> 8 rad/s
 * (0.4 m/s) needs K_p * 8 = 9.6 V < 12 V: no saturation, no overshoot; float
 * simulation of the coupled 2-wheel plant with the 8 ms speed boxcar:
 * 2 % settling 59 ms, overshoot 0 (common), 0.3 % (spin in place).
 * Checked in tests/c/test_wheel_pi.c and test_robot_control.c. */
#define ROBOT_CFG_WHEEL_KP ROBOT_FX_RATIO(12, 10)    /* 1.2 V/(rad/s) */
#define ROBOT_CFG_WHEEL_KI ROBOT_FX_RATIO(15, 1)     /* 15 V/rad (V/s per rad/s) */
#define ROBOT_CFG_WHEEL_U_MAX_V ROBOT_CFG_SUPPLY_VOLTAGE_V /* saturate at the supply */

/* ---- planner / follower (paper eqs. 8-18) */
#define ROBOT_CFG_PLANNER_DIVIDER 10u              /* 1 kHz / 10 = 100 Hz, NOTES 3 */
#define ROBOT_CFG_W_G ROBOT_FX_RATIO(40, 1)        /* w_g of eq. (10), NOTES 3 (paper gives none) */
#define ROBOT_CFG_W_O ROBOT_FX_RATIO(1, 1)         /* w_o of eq. (10), paper section 3 "w_o = 1.0" */
#define ROBOT_CFG_K_Q ROBOT_FX_RATIO(4, 10)        /* K_q of eq. (16): 0.4 m/s (q = 1), NOTES 3 */
#define ROBOT_CFG_K_PHI ROBOT_FX_RATIO(2, 10)      /* K_phi of eq. (17): 0.2 m/s/rad, NOTES 3 */
#define ROBOT_CFG_GOAL_TOLERANCE_M ROBOT_FX_RATIO(2, 100) /* 0.02 m: stop (paper has no stop rule, NOTES 2) */
#define ROBOT_CFG_SLOW_RADIUS_M ROBOT_FX_RATIO(3, 10)     /* practical mode: slow down within 0.3 m */
#define ROBOT_CFG_MIN_SPEED_MPS ROBOT_FX_RATIO(5, 100)    /* practical mode: at least 0.05 m/s */
#define ROBOT_CFG_FOLLOW_MODE FOLLOW_PAPER                /* v = K_q (eq. 16) as printed */

/* ---- body, clearance floor, robust / auto (docs/navigation.md section 1) */
#define ROBOT_CFG_BODY_RADIUS_M ROBOT_FX_RATIO(20, 100)      /* r_b = 0.2 m: wheel base 0.3 m + tyres + frame */
#define ROBOT_CFG_CLEARANCE_MARGIN_M ROBOT_FX_RATIO(5, 100)  /* floor m = 0.05 m, every mode */
#define ROBOT_CFG_CLEARANCE_TARGET_M ROBOT_FX_RATIO(10, 100) /* c* = 0.10 m: auto holds it, robust prefers it */
#define ROBOT_CFG_AUTO_W_O_MIN ROBOT_FX_RATIO(2, 10)         /* auto's w_o bounds */
#define ROBOT_CFG_AUTO_W_O_MAX ROBOT_FX_RATIO(5, 1)

/* ---- operator heartbeat watchdog (ODrive-style, NOTES 7) */
#define ROBOT_CFG_HEARTBEAT_TIMEOUT_MS 500u        /* w_o -> default after 500 ms without Heartbeat */

/* ---- telemetry periods [ms] (the DBC comments: Status 10 Hz, Pose and
 * Velocity 50 Hz, BusHealth 1 Hz). 0 disables a frame. */
#define ROBOT_CFG_STATUS_PERIOD_MS 100u
#define ROBOT_CFG_POSE_PERIOD_MS 20u
#define ROBOT_CFG_VELOCITY_PERIOD_MS 20u
#define ROBOT_CFG_BUS_HEALTH_PERIOD_MS 1000u
#define ROBOT_CFG_NAV_STATUS_PERIOD_MS 100u

/* ---- drive fault detection (compile-time, robot.c) */
/* fault_drive_saturated: a wheel PI output clipped for this long without a
 * break [ms]. */
#define ROBOT_DRIVE_SATURATED_MS 200u
/* fault_stalled -> state FAULT (motors off): a wheel saturated while turning
 * slower than ROBOT_STALL_SPEED_RADPS for this long [ms]. At 12 V a free
 * wheel reaches 40 rad/s in ~0.2 s, so 0.5 s of saturation at < 1 rad/s is a
 * blocked wheel, not an acceleration. */
#define ROBOT_STALL_MS 500u
#define ROBOT_STALL_SPEED_RADPS ROBOT_FX_RATIO(1, 1)

#endif
