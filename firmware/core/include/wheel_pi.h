/*
 * wheel_pi.h - per-wheel PI velocity loop at 1 kHz with voltage saturation and
 * anti-windup (conditional integration / back-calculation, see wheel_pi.c).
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
    int64_t integral;        /* integrator state, format documented in wheel_pi.c */
    bool saturated;          /* last output was clipped */
} wheel_pi_t;

void wheel_pi_reset(wheel_pi_t *pi);
/* One 1 ms step: returns the voltage command [V] in [-u_max, u_max]. */
fx_t wheel_pi_step(wheel_pi_t *pi, const wheel_pi_params_t *params,
                   fx_t ref_radps, fx_t meas_radps);

#endif
