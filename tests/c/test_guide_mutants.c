/* SPDX-License-Identifier: MIT */
/*
 * test_guide_mutants.c - the goal-in-obstacle check of guide_step() at its
 * edges, which the mutation run (tools/mutation, target guide) found
 * untested: the floor r_b + m is exact to the LSB, and an entry removed from
 * the table no longer counts.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "guide.h"

#define M(x) ((fx_t)((x) * 65536.0 + 0.5))

static guide_job_t job;
static guide_work_t work;
static guide_path_t path;

static void job_reset(fx_t gx, fx_t gy)
{
    memset(&job, 0, sizeof job);
    job.goal.x = gx;
    job.goal.y = gy;
    job.body_radius_m = M(0.25);
    job.margin_m = M(0.125); /* floor 0.375 m, exact in Q16.16 */
    job.target_m = M(0.25);
    obstacle_table_clear(&job.table);
}

static void add_box(uint8_t i, double x, double y, double hx, double hy)
{
    obstacle_t o = { true, OBSTACLE_BOX, M(x), M(y), M(hx), M(hy) };
    obstacle_table_set(&job.table, i, &o);
}

/* kills: `< floor_m` moved to `<=` or to `< floor_m - 1` */
static void test_goal_exactly_at_the_floor_is_reachable_one_lsb_closer_is_not(void **state)
{
    (void)state;
    /* box face at x = 5.25; the goal on the axis beyond it */
    job_reset(M(5.25 + 0.375), 0);
    add_box(0, 5.0, 0, 0.25, 0.25);
    assert_int_equal(guide_plan(&job, &work, &path), GUIDE_OK);
    job.goal.x -= 1;
    assert_int_equal(guide_plan(&job, &work, &path), GUIDE_GOAL_IN_OBSTACLE);
}

/* kills: `ob->used` dropped: a removed entry keeps its data but is gone */
static void test_a_removed_obstacle_over_the_goal_does_not_count(void **state)
{
    (void)state;
    job_reset(M(5.0), 0);
    add_box(7, 5.0, 0, 0.25, 0.25);
    assert_int_equal(guide_plan(&job, &work, &path), GUIDE_GOAL_IN_OBSTACLE);
    assert_true(obstacle_table_remove(&job.table, 7));
    assert_int_equal(guide_plan(&job, &work, &path), GUIDE_OK);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_goal_exactly_at_the_floor_is_reachable_one_lsb_closer_is_not),
        cmocka_unit_test(test_a_removed_obstacle_over_the_goal_does_not_count),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
