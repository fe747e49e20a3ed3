/* SPDX-License-Identifier: MIT */
/*
 * test_nav.c - body clearance, the clearance floor, the bounded repulsion,
 * auto's w_o and the progress watchdog of nav.c against their definitions in
 * docs/navigation.md (sections 5-8), with a double model where a formula is
 * involved.
 */
#include <math.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "fxmath.h"
#include "nav.h"
#include "robot_config.h"

#define M(x) ((fx_t)lround((x) * 65536.0))
#define Q30(x) ((fx_unit_t)lround((x) * 1073741824.0))
#define D(x) ((double)(x) / 65536.0)

static obstacle_table_t table;
static nav_sense_t sense;

static void circle(unsigned i, double x, double y, double r)
{
    obstacle_t o = { true, OBSTACLE_CIRCLE, M(x), M(y), M(r), 0 };
    obstacle_table_set(&table, (uint8_t)i, &o);
}

static int setup(void **state)
{
    (void)state;
    obstacle_table_clear(&table);
    memset(&sense, 0, sizeof sense);
    return 0;
}

static void test_sense_reports_body_clearance_of_near_obstacles_only(void **state)
{
    (void)state;
    const fx_vec2_t p = { M(0), M(0) };
    circle(0, 1.0, 0, 0.3);   /* body clearance 0.5 */
    circle(1, 0, 2.0, 0.3);   /* 1.5: beyond the 1 m sense range */
    circle(2, -0.6, 0, 0.1);  /* 0.3 */
    nav_sense(&table, p, M(0.2), &sense);
    assert_int_equal(sense.near, (1u << 0) | (1u << 2));
    assert_true(fabs(D(sense.clearance_m) - 0.3) < 2e-5);
    table.entry[2].used = false;
    table.count--;
    nav_sense(&table, p, M(0.2), &sense);
    assert_true(fabs(D(sense.clearance_m) - 0.5) < 2e-5);
    obstacle_table_clear(&table);
    nav_sense(&table, p, M(0.2), &sense);
    assert_int_equal(sense.near, 0u);
    assert_int_equal(sense.clearance_m, NAV_CLEARANCE_NONE_M);
}

static void test_sense_in_two_halves_equals_the_whole_table(void **state)
{
    (void)state;
    nav_sense_t halves, whole;
    const fx_vec2_t p = { M(0.1), M(-0.2) };
    memset(&halves, 0, sizeof halves);
    for (unsigned i = 0; i < 32; i++) {
        circle(i, 0.3 * cos(i * 0.7) + 0.1, 0.6 * sin(i * 0.7) - 0.2, 0.05 + 0.01 * (i % 5));
    }
    nav_sense(&table, p, M(0.2), &whole);
    nav_sense_range(&table, p, M(0.2), 0, 16, &halves);
    nav_sense_range(&table, p, M(0.2), 16, 16, &halves);
    assert_int_equal(halves.near, whole.near);
    assert_int_equal(halves.clearance_m, whole.clearance_m);
    for (unsigned i = 0; i < 32; i++) {
        if (whole.near & (1u << i)) {
            assert_int_equal(halves.c_m[i], whole.c_m[i]);
            assert_int_equal(halves.n[i].x, whole.n[i].x);
        }
    }
    /* a removed entry is forgotten at once */
    nav_sense_forget(&halves, 3);
    assert_false(halves.near & (1u << 3));
}

static void test_floor_bound_is_alpha_h_over_closing_rate(void **state)
{
    (void)state;
    bool limited;
    const fx_t margin = M(0.05);
    sense.near = 1u;
    /* obstacle ahead (+x): away vector points back to -x */
    sense.n[0].x = -FX_UNIT_ONE;
    sense.n[0].y = 0;
    for (int i = 0; i < 200; i++) {
        const double c = 0.02 + i * 0.002;
        sense.c_m[0] = M(c);
        for (int a = -80; a <= 80; a += 10) {
            const double th = a * M_PI / 180.0;
            const fx_t v = nav_floor_speed(&sense, M(0.4), Q30(cos(th)), Q30(sin(th)), margin, &limited);
            const double k = cos(th), h = D(M(c)) - D(margin) - D(NAV_FLOOR_BUFFER_M);
            double expect = 0.4;
            if (k > 0) expect = h <= 0 ? 0 : fmin(0.4, 4.0 * h / k);
            if (fabs(D(v) - expect) >= 1e-4) print_message("c=%f th=%d v=%f expect=%f\n", c, a, D(v), expect);
            assert_true(fabs(D(v) - expect) < 1e-4);
            assert_true(limited == (expect < 0.4 - 1e-9) || fabs(expect - 0.4) < 1e-4);
        }
    }
    /* moving away or along: no bound, even at the floor */
    sense.c_m[0] = M(0.03);
    assert_int_equal(nav_floor_speed(&sense, M(0.4), Q30(-1.0), 0, margin, &limited), M(0.4));
    assert_int_equal(nav_floor_speed(&sense, M(0.4), 0, Q30(1.0), margin, &limited), M(0.4));
    assert_false(limited);
}

static void test_auto_w_o_integrates_the_clearance_error_within_bounds(void **state)
{
    (void)state;
    nav_params_t p = { M(0.2), M(0.05), M(0.10), M(0.2), M(5.0) };
    fx_t w = M(1.0);
    /* closer than the target: rises by 200 * 0.02 * 0.01 = 0.04 a step */
    w = nav_auto_w_o(w, M(0.08), &p, 10);
    assert_true(fabs(D(w) - 1.04) < 1e-4);
    for (int i = 0; i < 1000; i++) w = nav_auto_w_o(w, M(0.0), &p, 10);
    assert_int_equal(w, p.w_o_max);
    /* nothing near: sinks to the lower bound */
    for (int i = 0; i < 10; i++) w = nav_auto_w_o(w, NAV_CLEARANCE_NONE_M, &p, 10);
    assert_int_equal(w, p.w_o_min);
}

static nav_t nav;

static void run_steps(nav_input_t *in, follower_output_t *out, int steps)
{
    for (int i = 0; i < steps; i++) {
        (void)nav_step(&nav, in, out);
        while (nav_background(&nav)) {
        }
    }
}

static void base_input(nav_input_t *in, const follower_params_t *fp, const nav_params_t *np, double gx, double gy)
{
    memset(in, 0, sizeof *in);
    in->pos.x = 0;
    in->pos.y = 0;
    in->cos_th = FX_UNIT_ONE;
    in->goal.x = M(gx);
    in->goal.y = M(gy);
    in->dist_goal_m = M(hypot(gx, gy));
    in->w_g = M(40);
    in->w_o = M(1);
    in->period_ms = 10;
    in->fp = fp;
    in->params = np;
    in->table = &table;
    in->sense = &sense;
}

static const follower_params_t fp = { ROBOT_CFG_K_Q, ROBOT_CFG_K_PHI, ROBOT_CFG_GOAL_TOLERANCE_M,
                                      ROBOT_CFG_SLOW_RADIUS_M, ROBOT_CFG_MIN_SPEED_MPS };
static const nav_params_t np = { ROBOT_CFG_BODY_RADIUS_M, ROBOT_CFG_CLEARANCE_MARGIN_M,
                                 ROBOT_CFG_CLEARANCE_TARGET_M, ROBOT_CFG_AUTO_W_O_MIN, ROBOT_CFG_AUTO_W_O_MAX };

static void test_holds_still_until_the_first_plan_then_drives_toward_it(void **state)
{
    (void)state;
    nav_input_t in;
    follower_output_t out;
    memset(&nav, 0, sizeof nav);
    base_input(&in, &fp, &np, 3, 0);
    nav_begin(&nav);
    assert_int_equal(nav_step(&nav, &in, &out), NAV_PLANNING);
    assert_int_equal(out.v_right_mps, 0);
    assert_int_equal(out.v_left_mps, 0);
    assert_true(nav_background(&nav));
    while (nav_background(&nav)) {
    }
    assert_int_equal(nav_step(&nav, &in, &out), NAV_TRACKING);
    assert_int_equal(out.v_mps, ROBOT_CFG_K_Q); /* facing the goal, open field */
    assert_int_equal(out.phi_rad, 0);
}

static void test_repulsion_is_zero_beyond_the_influence_distance(void **state)
{
    (void)state;
    nav_input_t in;
    follower_output_t out, ref;
    memset(&nav, 0, sizeof nav);
    base_input(&in, &fp, &np, 3, 0);
    nav_begin(&nav);
    run_steps(&in, &ref, 2); /* planned, open field */
    /* an obstacle to the side, body clearance 0.1001 m (just beyond c* = 0.1) */
    sense.near = 1u;
    sense.c_m[0] = M(0.1001);
    sense.n[0].x = 0;
    sense.n[0].y = -FX_UNIT_ONE;
    (void)nav_step(&nav, &in, &out);
    assert_int_equal(out.phi_rad, ref.phi_rad);
    /* inside the influence distance: turned away (negative phi: to -y) */
    sense.c_m[0] = M(0.07);
    (void)nav_step(&nav, &in, &out);
    assert_true(out.phi_rad < -M(0.1));
    /* with w_o = 0 the repulsion vanishes */
    in.w_o = 0;
    (void)nav_step(&nav, &in, &out);
    assert_int_equal(out.phi_rad, ref.phi_rad);
}

static void test_no_progress_escapes_then_gives_up(void **state)
{
    (void)state;
    nav_input_t in;
    follower_output_t out;
    int escapes_seen = 0;
    memset(&nav, 0, sizeof nav);
    base_input(&in, &fp, &np, 3, 0);
    nav_begin(&nav);
    run_steps(&in, &out, 2);
    /* the robot never moves */
    for (int t = 20; t <= (int)NAV_GIVE_UP_MS + 100; t += 10) {
        const nav_state_t s = nav_step(&nav, &in, &out);
        while (nav_background(&nav)) {
        }
        if (s == NAV_ESCAPING && nav.escape_left_ms == NAV_ESCAPE_MS - 10u) escapes_seen++;
        if (s == NAV_UNREACHABLE) {
            assert_int_equal(nav.reason, NAV_REASON_NO_PROGRESS);
            assert_true(t >= (int)NAV_GIVE_UP_MS);
            assert_int_equal(out.v_right_mps, 0);
            assert_int_equal(out.v_left_mps, 0);
            break;
        }
    }
    assert_int_equal(nav.state, NAV_UNREACHABLE);
    assert_int_equal(nav.escapes, NAV_GIVE_UP_MS / NAV_STUCK_MS - 1u);
    assert_true(escapes_seen >= 3);
}

static void test_progress_resets_the_watchdog(void **state)
{
    (void)state;
    nav_input_t in;
    follower_output_t out;
    memset(&nav, 0, sizeof nav);
    base_input(&in, &fp, &np, 30, 0);
    nav_begin(&nav);
    run_steps(&in, &out, 2);
    for (int t = 0; t < 20000; t += 10) {
        in.pos.x += M(0.004); /* 0.4 m/s */
        in.dist_goal_m = M(30 - D(in.pos.x));
        (void)nav_step(&nav, &in, &out);
    }
    assert_int_equal(nav.state, NAV_TRACKING);
    assert_int_equal(nav.escapes, 0);
    assert_true(nav.stuck_ms < 200u);
}

int main(void)
{
#define T(f) cmocka_unit_test_setup(f, setup)
    const struct CMUnitTest tests[] = {
        T(test_sense_reports_body_clearance_of_near_obstacles_only),
        T(test_sense_in_two_halves_equals_the_whole_table),
        T(test_floor_bound_is_alpha_h_over_closing_rate),
        T(test_auto_w_o_integrates_the_clearance_error_within_bounds),
        T(test_holds_still_until_the_first_plan_then_drives_toward_it),
        T(test_repulsion_is_zero_beyond_the_influence_distance),
        T(test_no_progress_escapes_then_gives_up),
        T(test_progress_resets_the_watchdog),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
