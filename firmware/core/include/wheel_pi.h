/* SPDX-License-Identifier: MIT */
/*
 * wheel_pi.h - per-wheel PI velocity loop at 1 kHz with voltage saturation and
 * anti-windup by conditional integration (the integrator holds while the
 * output is clipped and the error pushes further into the limit; it is also
 * clamped to +-u_max). Integrator: Q32.32 volts in int64; no overflow for any
 * int32 inputs, gains and u_max (proof in wheel_pi.c, extremes tested in
 * tests/c/test_wheel_pi.c). Gains: robot_config.h.
 */
#ifndef SWIPENAV_WHEEL_PI_H
#define SWIPENAV_WHEEL_PI_H

#include <stdbool.h>

#include "fx.h"

typedef struct {
    fx_t kp_v_per_radps;     /* proportional gain [V/(rad/s)] */
    fx_t ki_v_per_rad;       /* integral gain [V/rad] (per second of error) */
    fx_t u_max_v;            /* output saturation [V] */
} wheel_pi_params_t;

typedef struct {
    int64_t integral;        /* integrator output u_I, Q32.32 volts, |.| <= u_max */
    bool saturated;          /* last step asked for more than +-u_max */
} wheel_pi_t;

void wheel_pi_reset(wheel_pi_t *pi);
/* One 1 ms step: returns the voltage command [V] in [-u_max, u_max]. */
fx_t wheel_pi_step(wheel_pi_t *pi, const wheel_pi_params_t *params,
                   fx_t ref_radps, fx_t meas_radps);

#endif
