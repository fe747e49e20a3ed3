/* SPDX-License-Identifier: MIT */
/*
 * test_wheel_pi.c - the 1 kHz wheel PI loop (wheel_pi.c) against a
 * first-order DC-motor model of one wheel of paper eq. (3), NOTES 3 values:
 *   tau theta_ddot = -theta_dot + K u,  tau = (d + o) / c = 77.8 ms,
 *   K = b / c = 3.33 rad/s/V  (40 rad/s at 12 V, NOTES 2 steady state),
 * discretised exactly at 1 ms (zero-order hold). Gains: robot_config.h.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <cmocka.h>

#include "robot_config.h"
#include "wheel_pi.h"

#define FX(x) ((fx_t)lround((x) * 65536.0))
#define TO_D(x) ((double)(x) / 65536.0)

static const double TAU_S = 0.0035 / 0.045;
static const double GAIN = 0.15 / 0.045;

typedef struct {
    double w; /* wheel speed rad/s */
    double a; /* exp(-dt/tau) */
} motor_t;

static void motor_init(motor_t *m, double w0)
{
    m->w = w0;
    m->a = exp(-0.001 / TAU_S);
}

static void motor_step(motor_t *m, fx_t volts)
{
    m->w = m->a * m->w + (1.0 - m->a) * GAIN * TO_D(volts);
}

static wheel_pi_params_t default_params(void)
{
    wheel_pi_params_t p = { ROBOT_CFG_WHEEL_KP, ROBOT_CFG_WHEEL_KI, ROBOT_CFG_WHEEL_U_MAX_V };
    return p;
}

/* Step 0 -> 8 rad/s (0.4 m/s cruise): within 2 % after 100 ms, overshoot
 * below 1 %, steady-state error below 1 mrad/s after 1 s, never saturates. */
static void test_pi_step_response_settles_within_100ms_without_overshoot(void **state)
{
    (void)state;
    wheel_pi_params_t p = default_params();
    wheel_pi_t pi;
    motor_t m;
    wheel_pi_reset(&pi);
    motor_init(&m, 0.0);
    double peak = 0.0, last_outside = 0.0;
    for (int k = 1; k <= 1000; k++) {
        fx_t u = wheel_pi_step(&pi, &p, FX(8.0), FX(m.w));
        assert_false(pi.saturated);
        motor_step(&m, u);
        if (m.w > peak) peak = m.w;
        if (fabs(m.w - 8.0) > 0.02 * 8.0) last_outside = k * 1e-3;
    }
    assert_true(last_outside < 0.100);
    assert_true(peak < 8.0 * 1.01);
    assert_true(fabs(m.w - 8.0) < 1e-3);
}

/* Same with a 4 ms measurement delay (the odometry boxcar): still settles
 * within 120 ms, overshoot below 5 %. */
static void test_pi_step_response_tolerates_speed_filter_delay(void **state)
{
    (void)state;
    wheel_pi_params_t p = default_params();
    wheel_pi_t pi;
    motor_t m;
    double delay[4] = { 0, 0, 0, 0 };
    wheel_pi_reset(&pi);
    motor_init(&m, 0.0);
    double peak = 0.0, last_outside = 0.0;
    for (int k = 1; k <= 1000; k++) {
        fx_t u = wheel_pi_step(&pi, &p, FX(8.0), FX(delay[k % 4]));
        motor_step(&m, u);
        delay[k % 4] = m.w;
        if (m.w > peak) peak = m.w;
        if (fabs(m.w - 8.0) > 0.02 * 8.0) last_outside = k * 1e-3;
    }
    assert_true(last_outside < 0.120);
    assert_true(peak < 8.0 * 1.05);
}

/* Anti-windup, the classic case: the wheel is blocked (speed 0) for 1 s
 * with the cruise set point 8 rad/s, then released. Conditional integration
 * stops the integrator where P + I reaches u_max (2.4 V, which is also the
 * steady-state voltage 8 rad/s * n K_b). After the release the wheel
 * overshoots by less than 12 % (measured 9.2 %: the integrator still gathers
 * during the rise) and is within 2 % of 8 rad/s in 300 ms (measured 220 ms;
 * the tail is the PI's slow mode at K_i/K_p = 12.5 1/s, the price of the
 * pole-zero cancellation that makes the plain step overshoot-free). A PI
 * without anti-windup winds to 15 V/rad * 8 rad/s * 1 s = 120 V, runs the
 * wheel up to > 20 rad/s and needs > 0.6 s: see the next test. */
static void test_pi_anti_windup_recovers_from_blocked_wheel_quickly(void **state)
{
    (void)state;
    wheel_pi_params_t p = default_params();
    wheel_pi_t pi;
    motor_t m;
    const int64_t i_max = (int64_t)p.u_max_v * 65536;
    wheel_pi_reset(&pi);
    motor_init(&m, 0.0);
    for (int k = 0; k < 1000; k++) {
        (void)wheel_pi_step(&pi, &p, FX(8.0), 0);
        assert_true(pi.integral <= i_max && pi.integral >= -i_max);
    }
    assert_true(pi.saturated);
    assert_true(llabs(pi.integral - (int64_t)FX(2.4) * 65536) < ((int64_t)1 << 32) / 100);
    double last_outside = 0.0, peak = 0.0;
    for (int k = 1; k <= 1000; k++) {
        fx_t u = wheel_pi_step(&pi, &p, FX(8.0), FX(m.w));
        motor_step(&m, u);
        if (fabs(m.w - 8.0) > 0.02 * 8.0) last_outside = k * 1e-3;
        if (m.w > peak) peak = m.w;
    }
    assert_true(last_outside < 0.300);
    assert_true(peak < 8.0 * 1.12);
}

/* Unreachable set point: 2 s at 100 rad/s (the motor tops out at 40 rad/s
 * at 12 V), then 8 rad/s. The integrator stays frozen near 0 during the
 * saturation (never beyond u_max), the loop brakes at -12 V and leaves the
 * saturation within 40 ms, never overshoots above 8 rad/s afterwards and is
 * within 2 % after 450 ms (the tail is the PI's linear response to its frozen
 * integrator, time constant K_p/K_i = 80 ms; without anti-windup > 1 s). */
static void test_pi_anti_windup_unreachable_set_point_recovers(void **state)
{
    (void)state;
    wheel_pi_params_t p = default_params();
    wheel_pi_t pi;
    motor_t m;
    const int64_t i_max = (int64_t)p.u_max_v * 65536;
    wheel_pi_reset(&pi);
    motor_init(&m, 0.0);
    for (int k = 0; k < 2000; k++) {
        fx_t u = wheel_pi_step(&pi, &p, FX(100.0), FX(m.w));
        motor_step(&m, u);
        assert_true(pi.integral <= i_max && pi.integral >= -i_max);
    }
    assert_true(pi.saturated);
    assert_true(fabs(m.w - 40.0) < 0.05); /* saturated at 12 V: u / (n K_b) */
    double last_outside = 0.0, last_sat = 0.0, peak_after = 0.0;
    for (int k = 1; k <= 1000; k++) {
        fx_t u = wheel_pi_step(&pi, &p, FX(8.0), FX(m.w));
        motor_step(&m, u);
        if (pi.saturated) last_sat = k * 1e-3;
        if (fabs(m.w - 8.0) > 0.02 * 8.0) last_outside = k * 1e-3;
        if (k > 60 && m.w > peak_after) peak_after = m.w;
    }
    assert_true(last_sat < 0.040);
    assert_true(last_outside < 0.450);
    assert_true(peak_after <= 8.0 * 1.001);
}

/* The reference: the same PI in float without anti-windup (integrator
 * unclamped, output clipped) after the same blocked-wheel second needs more
 * than 0.6 s to settle, 4x longer than wheel_pi. */
static void test_pi_without_anti_windup_would_recover_much_slower(void **state)
{
    (void)state;
    /* naive float PI, same gains, output clipped, integrator unclamped */
    double kp = TO_D(ROBOT_CFG_WHEEL_KP), ki = TO_D(ROBOT_CFG_WHEEL_KI);
    double integ = 0.0, w = 0.0, a = exp(-0.001 / TAU_S);
    for (int k = 0; k < 1000; k++) { /* blocked wheel, as above */
        integ += ki * (8.0 - w) * 1e-3;
    }
    double last_outside = 0.0, peak = 0.0;
    for (int k = 1; k <= 5000; k++) {
        double e = 8.0 - w;
        integ += ki * e * 1e-3;
        double u = fmax(-12.0, fmin(12.0, kp * e + integ));
        w = a * w + (1 - a) * GAIN * u;
        if (fabs(w - 8.0) > 0.16) last_outside = k * 1e-3;
        if (w > peak) peak = w;
    }
    assert_true(last_outside > 0.6);
    assert_true(peak > 20.0);
}

/* Integrator format: Q32.32 volts; n steps of constant error e at K_i add
 * exactly n * round(K_i e / 1000) (rounded per step). */
static void test_pi_integrator_is_q32_32_volts(void **state)
{
    (void)state;
    wheel_pi_params_t p = { 0, FX(15.0), FX(12.0) };
    wheel_pi_t pi;
    wheel_pi_reset(&pi);
    const fx_t e = FX(0.5);
    for (int k = 0; k < 100; k++) {
        (void)wheel_pi_step(&pi, &p, e, 0);
    }
    const int64_t per_step = ((int64_t)p.ki_v_per_rad * e + 500) / 1000;
    assert_int_equal(pi.integral, 100 * per_step);
    /* 15 V/rad * 0.5 rad/s * 0.1 s = 0.75 V */
    fx_t u = wheel_pi_step(&pi, &p, 0, 0);
    assert_true(abs(u - FX(0.75)) <= 1);
}

/* Overflow proof by test: every combination of extreme inputs (run under
 * UBSan in the c-san build) gives an output inside [-u_max, u_max] and a
 * bounded integrator. */
static void test_pi_extreme_inputs_never_overflow(void **state)
{
    (void)state;
    const fx_t vals[] = { INT32_MIN, INT32_MIN + 1, -FX(1000.0), -1, 0, 1, FX(1000.0), INT32_MAX };
    const fx_t gains[] = { 0, 1, FX(1.2), FX(15.0), INT32_MAX };
    const fx_t umax[] = { 1, FX(12.0), INT32_MAX };
    for (size_t g1 = 0; g1 < sizeof gains / sizeof gains[0]; g1++)
    for (size_t g2 = 0; g2 < sizeof gains / sizeof gains[0]; g2++)
    for (size_t um = 0; um < sizeof umax / sizeof umax[0]; um++) {
        wheel_pi_params_t p = { gains[g1], gains[g2], umax[um] };
        wheel_pi_t pi;
        wheel_pi_reset(&pi);
        for (int rep = 0; rep < 3; rep++)
        for (size_t a = 0; a < sizeof vals / sizeof vals[0]; a++)
        for (size_t b = 0; b < sizeof vals / sizeof vals[0]; b++) {
            fx_t u = wheel_pi_step(&pi, &p, vals[a], vals[b]);
            assert_true(u <= p.u_max_v && u >= -p.u_max_v);
            assert_true(pi.integral <= (int64_t)p.u_max_v * 65536);
            assert_true(pi.integral >= -(int64_t)p.u_max_v * 65536);
        }
    }
}

static void test_pi_saturated_flag_tracks_clipping(void **state)
{
    (void)state;
    wheel_pi_params_t p = default_params();
    wheel_pi_t pi;
    wheel_pi_reset(&pi);
    fx_t u = wheel_pi_step(&pi, &p, FX(20.0), 0); /* 1.2 * 20 = 24 V > 12 V */
    assert_true(pi.saturated);
    assert_int_equal(u, p.u_max_v);
    u = wheel_pi_step(&pi, &p, -FX(20.0), 0);
    assert_true(pi.saturated);
    assert_int_equal(u, -p.u_max_v);
    u = wheel_pi_step(&pi, &p, FX(1.0), 0);
    assert_false(pi.saturated);
    wheel_pi_reset(&pi);
    assert_int_equal(pi.integral, 0);
    assert_false(pi.saturated);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pi_step_response_settles_within_100ms_without_overshoot),
        cmocka_unit_test(test_pi_step_response_tolerates_speed_filter_delay),
        cmocka_unit_test(test_pi_anti_windup_recovers_from_blocked_wheel_quickly),
        cmocka_unit_test(test_pi_anti_windup_unreachable_set_point_recovers),
        cmocka_unit_test(test_pi_without_anti_windup_would_recover_much_slower),
        cmocka_unit_test(test_pi_integrator_is_q32_32_volts),
        cmocka_unit_test(test_pi_extreme_inputs_never_overflow),
        cmocka_unit_test(test_pi_saturated_flag_tracks_clipping),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
