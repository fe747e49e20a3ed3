/* SPDX-License-Identifier: MIT */
/*
 * test_odometry.c - odometry.c on known wheel motions against exact
 * geometry (computed in double from the integer counts and the configured
 * Q16.16 r, L): straight line, spin in place, circle arc, encoder wrap at
 * 2^32, exact (non-drifting) heading, speed filter and eqs. (1)-(2).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "odometry.h"
#include "robot_config.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
/* 128-bit reference for odometry_mul_shr (GCC/Clang extension, tests only) */
__extension__ typedef __int128 i128;

#define TO_D(x) ((double)(x) / 65536.0)
#define FX(x) ((fx_t)lround((x) * 65536.0))
#define LSB (1.0 / 65536.0)

static odometry_params_t params(void)
{
    odometry_params_t p = { ROBOT_CFG_WHEEL_RADIUS_M, ROBOT_CFG_WHEEL_BASE_M,
                            ROBOT_CFG_ENCODER_COUNTS_PER_WHEEL_REV };
    return p;
}

static double wrap(double a)
{
    a = fmod(a, 2.0 * M_PI);
    if (a > M_PI) a -= 2.0 * M_PI;
    if (a <= -M_PI) a += 2.0 * M_PI;
    return a;
}

static double ang_err(double a, double b)
{
    return fabs(wrap(a - b));
}

/* Drive both wheels with constant per-tick counts; returns final counts. */
static void drive(odometry_t *o, const odometry_params_t *p, uint32_t *cr, uint32_t *cl,
                  int32_t dr, int32_t dl, int ticks)
{
    for (int k = 0; k < ticks; k++) {
        *cr += (uint32_t)dr;
        *cl += (uint32_t)dl;
        odometry_update(o, p, *cr, *cl);
    }
}

static void test_mul_shr_matches_128bit_product(void **state)
{
    (void)state;
    srand(1);
    const int64_t edge[] = { 0, 1, -1, INT64_MAX, -INT64_MAX, (int64_t)1 << 62, 7244019458077122842LL,
                             INT32_MAX, INT32_MIN, 3277, -123456789012345LL };
    for (int t = 0; t < 200000; t++) {
        int64_t a, b;
        if (t < 121 * 2) {
            a = edge[(t / 11) % 11];
            b = edge[t % 11];
        } else {
            uint64_t ua = ((uint64_t)rand() << 42) ^ ((uint64_t)rand() << 21) ^ (uint64_t)rand();
            uint64_t ub = ((uint64_t)rand() << 42) ^ ((uint64_t)rand() << 21) ^ (uint64_t)rand();
            a = (int64_t)((ua & 0x7FFFFFFFFFFFFFFFull) >> (rand() % 63));
            b = (int64_t)((ub & 0x7FFFFFFFFFFFFFFFull) >> (rand() % 63));
            if (rand() & 1) a = -a;
            if (rand() & 1) b = -b;
        }
        unsigned s = 1u + (unsigned)(rand() % 126);
        i128 p = (i128)a * b;
        i128 mag = p < 0 ? -p : p;
        mag = (mag + ((i128)1 << (s - 1))) >> s;
        i128 expect = p < 0 ? -mag : mag;
        int64_t got = odometry_mul_shr(a, b, s);
        if (expect > INT64_MAX) {
            assert_true(got == INT64_MAX);
        } else if (expect < -INT64_MAX) {
            assert_true(got == -INT64_MAX);
        } else {
            assert_true(got == (int64_t)expect);
        }
    }
}

/* 2 m straight: x = n (dR + dL) pi r / cpr, y = 0, theta = 0. */
static void test_straight_line_matches_exact_distance(void **state)
{
    (void)state;
    odometry_params_t p = params();
    odometry_t o;
    uint32_t cr = 1000, cl = 5000;
    odometry_init(&o, cr, cl);
    const int n = 5000, d = 78; /* 78 counts/ms ~ 8 rad/s cruise */
    drive(&o, &p, &cr, &cl, d, d, n);
    const double r = TO_D(p.wheel_radius_m);
    const double x = n * 2.0 * d * M_PI * r / p.counts_per_rev;
    assert_true(fabs(TO_D(o.x_m) - x) <= 2 * LSB);
    assert_true(abs(o.y_m) <= 1);
    assert_int_equal(o.theta_rad, 0);
    assert_int_equal(o.diff_counts, 0);
    /* speed of the last 8 ms: 78 counts/ms */
    const double w = d * 2.0 * M_PI * 1000.0 / p.counts_per_rev;
    assert_true(fabs(TO_D(o.wheel_speed_r_radps) - w) <= LSB);
    assert_true(fabs(TO_D(o.v_mps) - r * w) <= 2 * LSB); /* eq. (1) */
    assert_int_equal(o.omega_radps, 0);                   /* eq. (2) */
}

/* Spin in place 10.3 turns: heading 2 pi r (sum dR - sum dL) / (cpr L)
 * within 1 LSB at every step; the position does not move. */
static void test_spin_in_place_heading_is_exact_and_position_fixed(void **state)
{
    (void)state;
    odometry_params_t p = params();
    odometry_t o;
    uint32_t cr = 0, cl = 0;
    odometry_init(&o, cr, cl);
    const double r = TO_D(p.wheel_radius_m), L = TO_D(p.wheel_base_m);
    const double turn_counts = p.counts_per_rev * L / r / 2.0; /* per wheel, one turn */
    const int ticks = (int)(10.3 * turn_counts / 37.0);
    double worst = 0;
    for (int k = 1; k <= ticks; k++) {
        cr += 37u;
        cl -= 37u;
        odometry_update(&o, &p, cr, cl);
        const double exact = 2.0 * M_PI * r * (2.0 * 37.0 * k) / (p.counts_per_rev * L);
        const double e = ang_err(TO_D(o.theta_rad), exact);
        if (e > worst) worst = e;
        assert_true(o.theta_rad > -FX_PI && o.theta_rad <= FX_PI);
    }
    assert_true(worst <= 1.0 * LSB);
    assert_int_equal(o.x_m, 0);
    assert_int_equal(o.y_m, 0);
    assert_int_equal(o.diff_counts, (int64_t)2 * 37 * ticks);
    /* eq. (2): omega = r (wR - wL) / L, wR = -wL */
    const double w = 37.0 * 2.0 * M_PI * 1000.0 / p.counts_per_rev;
    assert_true(fabs(TO_D(o.omega_radps) - r * 2.0 * w / L) <= 4 * LSB);
    assert_true(abs(o.v_mps) <= 1);
}

/* Circle arc: constant dR = 60, dL = 40 per tick. Radius
 * R = (L/2) (dR + dL)/(dR - dL); after n ticks the heading is
 * th = 2 pi r n (dR - dL)/(cpr L) and the position (R sin th, R (1 - cos th)). */
static void test_circle_arc_matches_exact_geometry(void **state)
{
    (void)state;
    odometry_params_t p = params();
    odometry_t o;
    uint32_t cr = 0, cl = 0;
    odometry_init(&o, cr, cl);
    const double r = TO_D(p.wheel_radius_m), L = TO_D(p.wheel_base_m);
    const double R = L / 2.0 * 100.0 / 20.0;
    const int n = 25000; /* more than one full circle */
    double worst = 0;
    for (int k = 1; k <= n; k++) {
        cr += 60u;
        cl += 40u;
        odometry_update(&o, &p, cr, cl);
        if (k % 500 == 0) {
            const double th = 2.0 * M_PI * r * k * 20.0 / (p.counts_per_rev * L);
            const double ex = R * sin(th), ey = R * (1.0 - cos(th));
            const double e = hypot(TO_D(o.x_m) - ex, TO_D(o.y_m) - ey);
            if (e > worst) worst = e;
            assert_true(ang_err(TO_D(o.theta_rad), th) <= LSB);
        }
    }
    print_message("circle arc R=%.3f m, %d ticks: worst position error %.2e m\n", R, n, worst);
    assert_true(worst < 1e-4);
}

/* Counters wrapping at 2^32 (both directions) give the same result as the
 * same motion from 0. */
static void test_encoder_wrap_around_at_2_pow_32_is_seamless(void **state)
{
    (void)state;
    odometry_params_t p = params();
    odometry_t a, b;
    uint32_t ar = 0, al = 0;
    uint32_t br = 0xFFFFFFFFu - 3000u, bl = 2000u; /* right wraps forward, left backwards */
    odometry_init(&a, ar, al);
    odometry_init(&b, br, bl);
    for (int k = 0; k < 400; k++) {
        ar += 21u; al -= 9u;
        br += 21u; bl -= 9u;
        odometry_update(&a, &p, ar, al);
        odometry_update(&b, &p, br, bl);
    }
    assert_true(br < 0x10000u);     /* did wrap */
    assert_true(bl > 0xFFFF0000u);  /* did wrap */
    assert_int_equal(a.x_m, b.x_m);
    assert_int_equal(a.y_m, b.y_m);
    assert_int_equal(a.theta_rad, b.theta_rad);
    assert_int_equal(a.wheel_speed_r_radps, b.wheel_speed_r_radps);
    assert_int_equal(a.wheel_speed_l_radps, b.wheel_speed_l_radps);
    assert_true(a.wheel_speed_r_radps > 0 && a.wheel_speed_l_radps < 0);
}

/* Random wheel motion for 10 minutes of ticks: the heading stays within
 * 1 LSB of the exact value (no drift), the speed estimate equals the exact
 * mean of the last 8 ms. */
static void test_heading_does_not_drift_over_random_motion(void **state)
{
    (void)state;
    odometry_params_t p = params();
    odometry_t o;
    uint32_t cr = 77, cl = 0xFFFFFF00u;
    odometry_init(&o, cr, cl);
    const double r = TO_D(p.wheel_radius_m), L = TO_D(p.wheel_base_m);
    int64_t diff = 0;
    int32_t hr[8] = { 0 };
    double worst = 0;
    srand(7);
    for (int k = 0; k < 600000; k++) {
        int32_t dr = rand() % 801 - 400, dl = rand() % 801 - 400;
        cr += (uint32_t)dr;
        cl += (uint32_t)dl;
        diff += dr - dl;
        hr[k % 8] = dr;
        odometry_update(&o, &p, cr, cl);
        if (k % 97 == 0) {
            const double exact = 2.0 * M_PI * r * (double)diff / (p.counts_per_rev * L);
            const double e = ang_err(TO_D(o.theta_rad), exact);
            if (e > worst) worst = e;
        }
        if (k >= 8 && k % 1009 == 0) {
            int32_t s = 0;
            for (int i = 0; i < 8; i++) s += hr[i];
            const double w = s * 2.0 * M_PI * 1000.0 / (p.counts_per_rev * 8.0);
            assert_true(fabs(TO_D(o.wheel_speed_r_radps) - w) <= LSB);
        }
    }
    print_message("heading worst error over 600000 ticks: %.2f LSB\n", worst / LSB);
    assert_true(worst <= LSB);
    assert_int_equal(o.diff_counts, diff);
}

/* Speed filter: a step from 0 to 78 counts/ms reaches the full value after
 * exactly 8 ticks (the boxcar), rising linearly: 4 ms group delay. */
static void test_speed_filter_is_8ms_boxcar(void **state)
{
    (void)state;
    odometry_params_t p = params();
    odometry_t o;
    uint32_t cr = 0, cl = 0;
    odometry_init(&o, cr, cl);
    const double w = 80.0 * 2.0 * M_PI * 1000.0 / p.counts_per_rev;
    for (int k = 1; k <= 12; k++) {
        cr += 80u;
        cl += 80u;
        odometry_update(&o, &p, cr, cl);
        const double expect = w * (k < 8 ? k : 8) / 8.0;
        assert_true(fabs(TO_D(o.wheel_speed_r_radps) - expect) <= LSB);
    }
}

/* set_pose keeps the encoder baseline: after setting (1, 2, pi/2), a
 * straight move goes along +y. */
static void test_set_pose_then_straight_moves_along_heading(void **state)
{
    (void)state;
    odometry_params_t p = params();
    odometry_t o;
    uint32_t cr = 500, cl = 600;
    odometry_init(&o, cr, cl);
    drive(&o, &p, &cr, &cl, 10, 30, 100);
    odometry_set_pose(&o, FX(1.0), FX(2.0), FX_HALF_PI);
    assert_int_equal(o.x_m, FX(1.0));
    assert_int_equal(o.y_m, FX(2.0));
    assert_int_equal(o.theta_rad, FX_HALF_PI);
    drive(&o, &p, &cr, &cl, 50, 50, 1000);
    const double dist = 1000 * 100.0 * M_PI * TO_D(p.wheel_radius_m) / p.counts_per_rev;
    assert_true(fabs(TO_D(o.x_m) - 1.0) < 1e-5);
    assert_true(fabs(TO_D(o.y_m) - (2.0 + dist)) < 1e-5);
    /* an angle outside (-pi, pi] is wrapped */
    odometry_set_pose(&o, 0, 0, FX(3.0 * M_PI / 2.0));
    assert_true(fabs(TO_D(o.theta_rad) + M_PI / 2.0) < 2 * LSB);
}

static void test_params_valid_rejects_out_of_range_geometry(void **state)
{
    (void)state;
    odometry_params_t p = params();
    assert_true(odometry_params_valid(&p));
    p.wheel_radius_m = 0;
    assert_false(odometry_params_valid(&p));
    p = params(); p.wheel_radius_m = -FX(0.05);
    assert_false(odometry_params_valid(&p));
    p = params(); p.wheel_radius_m = FX(1.5);
    assert_false(odometry_params_valid(&p));
    p = params(); p.wheel_base_m = 0;
    assert_false(odometry_params_valid(&p));
    p = params(); p.wheel_base_m = FX(17.0);
    assert_false(odometry_params_valid(&p));
    p = params(); p.counts_per_rev = 0;
    assert_false(odometry_params_valid(&p));
    p = params(); p.counts_per_rev = (1u << 22) + 1u;
    assert_false(odometry_params_valid(&p));
    p = params(); p.wheel_radius_m = FX(0.01); p.counts_per_rev = 1u << 22; /* 4.2e8 counts/m */
    assert_false(odometry_params_valid(&p));
    assert_false(odometry_params_valid(NULL));
}

/* Changing the geometry mid-run keeps the pose and continues with the new
 * constants. */
static void test_geometry_change_keeps_pose(void **state)
{
    (void)state;
    odometry_params_t p = params();
    odometry_t o;
    uint32_t cr = 0, cl = 0;
    odometry_init(&o, cr, cl);
    drive(&o, &p, &cr, &cl, 60, 40, 3000);
    const fx_t x = o.x_m, y = o.y_m, th = o.theta_rad;
    odometry_params_t q = p;
    q.wheel_radius_m = FX(0.1);
    odometry_update(&o, &q, cr, cl); /* no motion in this tick */
    assert_int_equal(o.x_m, x);
    assert_int_equal(o.y_m, y);
    assert_int_equal(o.theta_rad, th);
    drive(&o, &q, &cr, &cl, 50, 50, 100); /* straight with r = 0.1 */
    const double dist = 100 * 100.0 * M_PI * TO_D(q.wheel_radius_m) / q.counts_per_rev;
    assert_true(fabs(hypot(TO_D(o.x_m - x), TO_D(o.y_m - y)) - dist) < 1e-5);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mul_shr_matches_128bit_product),
        cmocka_unit_test(test_straight_line_matches_exact_distance),
        cmocka_unit_test(test_spin_in_place_heading_is_exact_and_position_fixed),
        cmocka_unit_test(test_circle_arc_matches_exact_geometry),
        cmocka_unit_test(test_encoder_wrap_around_at_2_pow_32_is_seamless),
        cmocka_unit_test(test_heading_does_not_drift_over_random_motion),
        cmocka_unit_test(test_speed_filter_is_8ms_boxcar),
        cmocka_unit_test(test_set_pose_then_straight_moves_along_heading),
        cmocka_unit_test(test_params_valid_rejects_out_of_range_geometry),
        cmocka_unit_test(test_geometry_change_keeps_pose),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
