/* SPDX-License-Identifier: MIT */
/*
 * test_guide.c - the guide planner (firmware/core/src/guide.c) against
 * independent geometry: octagons contain the inflated obstacles and have
 * their vertices on the boundary, the exact segment test agrees with dense
 * sampling, plans go round obstacles on the shortest side, never through an
 * inflated obstacle, fall back to the narrower inflation in a narrow gap,
 * and report enclosed goals and goals inside obstacles
 * (docs/navigation.md section 3).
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

#include "guide.h"
#define TEST_RNG_SEED 0x5EEDu
#include "test_rng.h"

#define M(x) ((fx_t)lround((x) * 65536.0))
#define U(x) ((int32_t)lround((x) * 1024.0))

static guide_job_t job;
static guide_work_t work;
static guide_path_t path;

static void job_reset(double sx, double sy, double gx, double gy)
{
    memset(&job, 0, sizeof job);
    job.start.x = M(sx);
    job.start.y = M(sy);
    job.goal.x = M(gx);
    job.goal.y = M(gy);
    job.body_radius_m = M(0.2);
    job.margin_m = M(0.05);
    job.target_m = M(0.10);
    obstacle_table_clear(&job.table);
}

static void add_circle(unsigned i, double x, double y, double r)
{
    obstacle_t o = { true, OBSTACLE_CIRCLE, M(x), M(y), M(r), 0 };
    obstacle_table_set(&job.table, (uint8_t)i, &o);
}

static void add_box(unsigned i, double x, double y, double hx, double hy)
{
    obstacle_t o = { true, OBSTACLE_BOX, M(x), M(y), M(hx), M(hy) };
    obstacle_table_set(&job.table, (uint8_t)i, &o);
}

static double obstacle_dist(const obstacle_t *o, double x, double y)
{
    const double cx = o->x_m / 65536.0, cy = o->y_m / 65536.0, hx = o->half_x_m / 65536.0,
                 hy = o->half_y_m / 65536.0;
    if (o->shape == OBSTACLE_CIRCLE) {
        double d = hypot(x - cx, y - cy) - hx;
        return d > 0 ? d : 0;
    }
    return hypot(fmax(fabs(x - cx) - hx, 0), fmax(fabs(y - cy) - hy, 0));
}

static double path_length(void)
{
    double l = 0, px = path.start.x / 65536.0, py = path.start.y / 65536.0;
    for (unsigned i = 0; i < path.count; i++) {
        double x = path.wp[i].x / 65536.0, y = path.wp[i].y / 65536.0;
        l += hypot(x - px, y - py);
        px = x;
        py = y;
    }
    return l;
}

/* smallest distance from the polyline to any obstacle of the table */
static double path_clearance(void)
{
    double best = 1e9, px = path.start.x / 65536.0, py = path.start.y / 65536.0;
    for (unsigned i = 0; i < path.count; i++) {
        double x = path.wp[i].x / 65536.0, y = path.wp[i].y / 65536.0;
        for (int s = 0; s <= 400; s++) {
            double t = s / 400.0, qx = px + t * (x - px), qy = py + t * (y - py);
            for (unsigned k = 0; k < PLANNER_MAX_OBSTACLES; k++) {
                if (job.table.entry[k].used) {
                    double d = obstacle_dist(&job.table.entry[k], qx, qy);
                    if (d < best) best = d;
                }
            }
        }
        px = x;
        py = y;
    }
    return best;
}

static void test_units_round_half_up(void **state)
{
    (void)state;
    assert_int_equal(guide_units(0), 0);
    assert_int_equal(guide_units(31), 0);
    assert_int_equal(guide_units(32), 1);
    assert_int_equal(guide_units(-32), 0);
    assert_int_equal(guide_units(-33), -1);
    assert_int_equal(guide_units(65536), 1024);
    assert_int_equal(guide_units(INT32_MAX), 33554432);
    assert_int_equal(guide_units(INT32_MIN), -33554432);
}

static void test_octagon_vertices_on_boundary_and_contain_inflated_shape(void **state)
{
    (void)state;
        for (int n = 0; n < 2000; n++) {
        const int32_t hx = (int32_t)((uint32_t)rnd64() % 4000u), hy = (int32_t)((uint32_t)rnd64() % 4000u);
        const int32_t rho = 1 + (int32_t)((uint32_t)rnd64() % 2000u);
        guide_oct_t o = { (int32_t)((uint32_t)rnd64() % 20000u) - 10000, 77, hx + rho, hy + rho,
                          hx + hy + (int32_t)llround(rho * sqrt(2.0)) };
        for (unsigned k = 0; k < 8; k++) {
            int32_t x, y;
            guide_octagon_vertex(&o, k, &x, &y);
            const int64_t ax = llabs((int64_t)x - o.cx), ay = llabs((int64_t)y - o.cy);
            assert_true(ax <= o.a && ay <= o.b && ax + ay <= o.c);
            /* on the boundary: two of the three constraints are tight */
            assert_true((ax == o.a) + (ay == o.b) + (ax + ay == o.c) >= 2);
        }
        /* the rounded box of half sizes hx, hy and radius rho lies inside */
        for (int s = 0; s < 64; s++) {
            const double ang = s * (2 * M_PI / 64);
            const double qx = (cos(ang) >= 0 ? hx : -hx) + rho * cos(ang);
            const double qy = (sin(ang) >= 0 ? hy : -hy) + rho * sin(ang);
            assert_true(fabs(qx) <= o.a + 0.5 && fabs(qy) <= o.b + 0.5 && fabs(qx) + fabs(qy) <= o.c + 1.0);
        }
    }
}

/* dense sampling: a sampled point strictly inside the shrunk octagon */
static int sampled_blocked(const guide_oct_t *o, int32_t px, int32_t py, int32_t qx, int32_t qy, double *t_in)
{
    const double a = o->a - GUIDE_PLAN_EPS, b = o->b - GUIDE_PLAN_EPS, c = o->c - GUIDE_PLAN_EPS;
    for (int i = 1; i < 4096; i++) {
        const double t = i / 4096.0;
        const double x = px + t * (qx - px) - o->cx, y = py + t * (qy - py) - o->cy;
        if (fabs(x) < a && fabs(y) < b && fabs(x + y) < c && fabs(x - y) < c) {
            *t_in = t;
            return 1;
        }
    }
    return 0;
}

static void test_segment_blocked_agrees_with_dense_sampling(void **state)
{
    (void)state;
        int blocked = 0, free_ = 0;
    for (int n = 0; n < 20000; n++) {
        const int32_t hx = (int32_t)((uint32_t)rnd64() % 600u), hy = (int32_t)((uint32_t)rnd64() % 600u);
        const int32_t rho = 50 + (int32_t)((uint32_t)rnd64() % 400u);
        guide_oct_t o = { 0, 0, hx + rho, hy + rho, hx + hy + (int32_t)llround(rho * sqrt(2.0)) };
        int32_t p[4];
        for (int k = 0; k < 4; k++) p[k] = (int32_t)((uint32_t)rnd64() % 4000u) - 2000;
        if (n % 5 == 0) { /* from a vertex, to test the boundary cases */
            guide_octagon_vertex(&o, (unsigned)(n / 5) & 7u, &p[0], &p[1]);
        }
        if (n % 7 == 0) { /* along a face */
            guide_octagon_vertex(&o, 0, &p[0], &p[1]);
            guide_octagon_vertex(&o, 1, &p[2], &p[3]);
        }
        double t_in;
        const bool exact = guide_segment_blocked(&o, p[0], p[1], p[2], p[3]);
        const int sampled = sampled_blocked(&o, p[0], p[1], p[2], p[3], &t_in);
        if (sampled) {
            assert_true(exact);
        }
        if (exact) {
            blocked++;
        } else {
            free_++;
        }
    }
    assert_true(blocked > 2000 && free_ > 2000);
}

static void test_open_field_plan_is_the_goal(void **state)
{
    (void)state;
    job_reset(0, 0, 5, 1);
    assert_int_equal(guide_plan(&job, &work, &path), GUIDE_OK);
    assert_int_equal(path.count, 1);
    assert_int_equal(path.wp[0].x, job.goal.x);
    assert_int_equal(path.wp[0].y, job.goal.y);
    assert_int_equal(path.remaining_after_m[0], 0);
    assert_false(path.truncated);
}

static void test_circle_on_the_line_goes_round_near_the_tangent_path(void **state)
{
    (void)state;
    job_reset(0, 0, 5, 0);
    add_circle(0, 2.5, 0.0, 0.4);
    add_circle(1, 2.5, 0.45, 0.02); /* a pebble above: the shorter way is below */
    assert_int_equal(guide_plan(&job, &work, &path), GUIDE_OK);
    assert_int_equal(path.level, 1);
    /* analytic shortest path round the circle inflated by r_b + c* = 0.3 */
    const double R = 0.7, dc = 2.5;
    const double tang = sqrt(dc * dc - R * R);
    const double arc = R * (M_PI - 2 * acos(R / dc)); /* symmetric approximation */
    const double l_true = 2 * tang + arc;
    const double l = path_length();
    assert_true(l >= l_true - 0.01);
    assert_true(l <= l_true * 1.02);
    for (unsigned i = 0; i + 1 < path.count; i++) {
        assert_true(path.wp[i].y < 0); /* below: the shorter side */
    }
    assert_true(path_clearance() >= 0.3 - 0.005);
}

static void test_wall_with_gap_goes_through_the_gap(void **state)
{
    (void)state;
    job_reset(0, 0, 6, 0);
    /* wall at x = 3 from y = -4 to 4, gap from 0.6 to 1.6 */
    add_box(0, 3, (-4 + 0.6) / 2, 0.1, (0.6 + 4) / 2);
    add_box(1, 3, (1.6 + 4) / 2, 0.1, (4 - 1.6) / 2);
    assert_int_equal(guide_plan(&job, &work, &path), GUIDE_OK);
    int through = 0;
    for (unsigned i = 0; i < path.count; i++) {
        const double x = path.wp[i].x / 65536.0, y = path.wp[i].y / 65536.0;
        if (fabs(x - 3) < 0.6 && y > 0.6 && y < 1.6) through = 1;
    }
    assert_true(through);
    assert_true(path_length() < 6.6);
    assert_true(path_clearance() >= 0.25);
}

static void test_narrow_gap_falls_back_to_the_floor_inflation(void **state)
{
    (void)state;
    job_reset(0, 0, 6, 0);
    /* gap of 0.56 m: closed at 0.3 m inflation, open at 0.26 m */
    add_box(0, 3, (-4 - 0.28) / 2, 0.1, (4 - 0.28) / 2);
    add_box(1, 3, (4 + 0.28) / 2, 0.1, (4 - 0.28) / 2);
    assert_int_equal(guide_plan(&job, &work, &path), GUIDE_OK);
    assert_int_equal(path.level, 2);
    assert_true(path_length() < 6.1);
    assert_true(path_clearance() >= 0.26 - 0.005);
}

static void test_enclosed_goal_has_no_path(void **state)
{
    (void)state;
    job_reset(0, 0, 5, 0);
    add_box(0, 5, 1.0, 1.0, 0.1);
    add_box(1, 5, -1.0, 1.0, 0.1);
    add_box(2, 4.0, 0, 0.1, 1.1);
    add_box(3, 6.0, 0, 0.1, 1.1);
    assert_int_equal(guide_plan(&job, &work, &path), GUIDE_NO_PATH);
    /* open one side wide: reachable */
    obstacle_table_remove(&job.table, 2);
    assert_int_equal(guide_plan(&job, &work, &path), GUIDE_OK);
}

static void test_goal_inside_the_floor_is_reported(void **state)
{
    (void)state;
    job_reset(0, 0, 5, 0.1);
    add_circle(0, 5, 0, 0.3);
    assert_int_equal(guide_plan(&job, &work, &path), GUIDE_GOAL_IN_OBSTACLE);
    /* 0.26 m from the surface: above r_b + m = 0.25, reachable */
    job.goal.y = M(0.56);
    assert_int_equal(guide_plan(&job, &work, &path), GUIDE_OK);
}

static void test_start_inside_the_inflation_still_plans(void **state)
{
    (void)state;
    /* body clearance 0.08 at the start: inside the 0.3 m octagon */
    job_reset(0, 0, 5, 0);
    add_box(0, 0.58, 0, 0.1, 0.5);
    assert_int_equal(guide_plan(&job, &work, &path), GUIDE_OK);
    assert_true(path.count >= 2);
}

static void test_symmetric_obstacle_tie_is_decided_by_the_node_order(void **state)
{
    (void)state;
    job_reset(0, 0, 5, 0);
    add_circle(0, 2.5, 0, 0.4);
    assert_int_equal(guide_plan(&job, &work, &path), GUIDE_OK);
    const int side = path.wp[0].y > 0 ? 1 : -1;
    for (int rep = 0; rep < 3; rep++) {
        assert_int_equal(guide_plan(&job, &work, &path), GUIDE_OK);
        assert_int_equal(path.wp[0].y > 0 ? 1 : -1, side);
    }
}

static void test_random_clutter_paths_stay_out_of_the_inflated_obstacles(void **state)
{
    (void)state;
        int planned = 0;
    uint32_t worst_tests = 0;
    for (int n = 0; n < 60; n++) {
        job_reset(0, 0, 4 + ((uint32_t)rnd64() % 300u) / 100.0, ((int)((uint32_t)rnd64() % 200u) - 100) / 100.0);
        const unsigned count = n < 50 ? 3u + (uint32_t)rnd64() % 10u : 32u;
        for (unsigned i = 0; i < count; i++) {
            const double x = 0.8 + ((uint32_t)rnd64() % 5000u) / 1000.0;
            const double y = ((int)((uint32_t)rnd64() % 5000u) - 2500) / 1000.0;
            const double h = 0.05 + ((uint32_t)rnd64() % 300u) / 1000.0;
            if (hypot(x, y) < 0.9 || hypot(x - job.goal.x / 65536.0, y - job.goal.y / 65536.0) < 0.9) continue;
            if ((uint32_t)rnd64() & 1u) add_circle(i, x, y, h); else add_box(i, x, y, h, 0.05 + h / 2);
        }
        const guide_result_t r = guide_plan(&job, &work, &path);
        if (work.edge_tests > worst_tests) worst_tests = work.edge_tests;
        if (r != GUIDE_OK) continue;
        planned++;
        const double need = path.level == 1 ? 0.3 : 0.26;
        assert_true(path_clearance() >= need - 0.006);
    }
    print_message("random clutter: %d of 60 planned, worst %u segment-octagon tests\n", planned, worst_tests);
    assert_true(planned >= 40);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_units_round_half_up),
        cmocka_unit_test(test_octagon_vertices_on_boundary_and_contain_inflated_shape),
        cmocka_unit_test(test_segment_blocked_agrees_with_dense_sampling),
        cmocka_unit_test(test_open_field_plan_is_the_goal),
        cmocka_unit_test(test_circle_on_the_line_goes_round_near_the_tangent_path),
        cmocka_unit_test(test_wall_with_gap_goes_through_the_gap),
        cmocka_unit_test(test_narrow_gap_falls_back_to_the_floor_inflation),
        cmocka_unit_test(test_enclosed_goal_has_no_path),
        cmocka_unit_test(test_goal_inside_the_floor_is_reported),
        cmocka_unit_test(test_start_inside_the_inflation_still_plans),
        cmocka_unit_test(test_symmetric_obstacle_tie_is_decided_by_the_node_order),
        cmocka_unit_test(test_random_clutter_paths_stay_out_of_the_inflated_obstacles),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
