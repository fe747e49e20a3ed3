/*
 * odometry.h - pose estimate from wheel encoder counts (dead reckoning with
 * eqs. (1)-(2)). Heading is kept exactly as the integer difference of the
 * accumulated counts, so it does not drift from rounding.
 */
#ifndef SWIPENAV_ODOMETRY_H
#define SWIPENAV_ODOMETRY_H

#include <stdint.h>

#include "fx.h"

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
} odometry_t;

void odometry_init(odometry_t *odo, uint32_t count_r, uint32_t count_l);
/* Set the pose (reset); keeps the encoder baseline. */
void odometry_set_pose(odometry_t *odo, fx_t x_m, fx_t y_m, fx_t theta_rad);
/* One 1 ms update with the newest raw encoder counts. */
void odometry_update(odometry_t *odo, const odometry_params_t *params,
                     uint32_t count_r, uint32_t count_l);

#endif
