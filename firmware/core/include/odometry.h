/* SPDX-License-Identifier: MIT */
/*
 * odometry.h - pose estimate from wheel encoder counts (dead reckoning with
 * eqs. (1)-(2)). Heading is kept exactly as the integer difference of the
 * accumulated counts, so it does not drift from rounding.
 *
 * Formats and error bounds are documented in odometry.c. Summary:
 *   theta_rad   within 1 LSB (1.5e-5 rad) of the exact heading
 *               2 pi r (sum dR - sum dL) / (cpr L) for the configured r, L,
 *               at any time (no accumulated rounding); no division per tick
 *               (a per-geometry reciprocal, exact enough for 0.73 LSB).
 *   x_m, y_m    midpoint integration per 1 ms tick, accumulated in int64
 *               counts * 2^24 (x_acc, y_acc), converted at 37-bit precision.
 *   wheel speed boxcar over the last ODOMETRY_SPEED_WINDOW ticks: the mean
 *               speed of the last 8 ms, delay 4 ms, resolution
 *               2 pi 1000 / (cpr * 8) rad/s (0.0128 rad/s at 61440 counts).
 *   v, omega    eqs. (1)-(2) from the two wheel speeds, within 1 LSB.
 */
#ifndef SWIPENAV_ODOMETRY_H
#define SWIPENAV_ODOMETRY_H

#include <stdbool.h>
#include <stdint.h>

#include "fx.h"

/* Speed estimate window in 1 ms ticks (power of two). */
#define ODOMETRY_SPEED_WINDOW 8u

typedef struct {
    fx_t wheel_radius_m;
    fx_t wheel_base_m;
    uint32_t counts_per_rev;
} odometry_params_t;

typedef struct {
    uint32_t last_r, last_l;     /* last raw encoder reads */
    int64_t diff_counts;         /* sum(dR) - sum(dL), exact heading */
    int64_t x_acc, y_acc;        /* position, format documented in odometry.c */
    fx_t x_m, y_m, theta_rad;    /* theta wrapped to (-pi, pi] */
    fx_t wheel_speed_r_radps, wheel_speed_l_radps; /* filtered, see odometry.c */
    fx_t v_mps, omega_radps;     /* eqs. (1)-(2) from the wheel speeds */
    /* --- private (odometry.c) --- */
    int64_t heading_num;         /* (diff_counts * r_fx) mod turn_den, in [0, turn_den) */
    fx_t x0_m, y0_m, theta0_rad; /* pose at the last odometry_set_pose() */
    uint32_t hist_r[ODOMETRY_SPEED_WINDOW], hist_l[ODOMETRY_SPEED_WINDOW];
    uint8_t hist_idx;
    fx_t sincos_theta;           /* angle of the cached sin/cos below */
    fx_unit_t sincos_sin, sincos_cos; /* fx_sincos(sincos_theta), Q2.30 */
    /* constants derived from the params (recomputed when they change) */
    bool derived_valid;
    odometry_params_t derived_for;
    int64_t turn_den;            /* cpr * L_fx: heading_num of one full turn, <= 2^42 */
    uint64_t k_turn;             /* round(2 pi 2^61 / turn_den): heading_num -> Q16.16 * 2^29 */
    int64_t k_pos;               /* pi r / cpr * 2^56 (m per count-sum, see .c) */
    int64_t k_speed;             /* 2 pi 1000 / (cpr N) * 2^48 */
    uint64_t speed_lim;          /* largest |count delta| with a one-multiply speed */
    uint64_t k_omega;            /* r / L in Q32.32 (eq. 2 without a division) */
    uint64_t omega_lim;          /* largest |wR - wL| with a one-multiply omega */
} odometry_t;

/* true when the params are inside the ranges odometry.c is proven for:
 * 0 < r <= 1 m, 0 < L <= 16 m, 1 <= cpr <= 2^22, cpr / r <= 2^25 per m. */
bool odometry_params_valid(const odometry_params_t *params);

void odometry_init(odometry_t *odo, uint32_t count_r, uint32_t count_l);
/* Set the pose (reset); keeps the encoder baseline. */
void odometry_set_pose(odometry_t *odo, fx_t x_m, fx_t y_m, fx_t theta_rad);
/* One 1 ms update with the newest raw encoder counts. */
void odometry_update(odometry_t *odo, const odometry_params_t *params,
                     uint32_t count_r, uint32_t count_l);

/* round(a * b / 2^s), 1 <= s <= 126, through a 128-bit product (no overflow
 * in the product); the result saturates to +-INT64_MAX. Exposed for tests. */
int64_t odometry_mul_shr(int64_t a, int64_t b, unsigned s);

#endif
