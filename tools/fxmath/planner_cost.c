/* SPDX-License-Identifier: MIT */
/*
 * planner_cost.c - workload for estimating the cost of one 100 Hz planner
 * step (planner_direction with a full 32-entry obstacle table, then
 * follower_step). Not a test: run it under valgrind's callgrind, see
 * tools/fxmath/planner_cost.sh, which prints instructions per call.
 *
 * Scene: 16 circles and 16 boxes (0.1-0.5 m) scattered over 10 m x 6 m, goal
 * (9, 0), robot positions along a line through the field. Arguments: number
 * of calls (default 1000), shape mix: "mixed" (default), "circles", "boxes".
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "follower.h"
#include "planner.h"

static uint32_t lcg = 12345u;
static fx_t rnd_fx(int32_t lo_mm, int32_t hi_mm)
{
    lcg = lcg * 1664525u + 1013904223u;
    int32_t mm = lo_mm + (int32_t)((lcg >> 8) % (uint32_t)(hi_mm - lo_mm));
    return (fx_t)(((int64_t)mm * 65536) / 1000);
}

int main(int argc, char **argv)
{
    static obstacle_table_t table;
    long n = argc > 1 ? strtol(argv[1], NULL, 10) : 1000;
    const char *mix = argc > 2 ? argv[2] : "mixed";
    follower_params_t fp = {26214, 13107, 1311, 19661, 3277};
    follower_output_t out;
    fx_vec2_t goal = {9 * 65536, 0};
    long got = 0;
    if (n <= 0 || (strcmp(mix, "mixed") && strcmp(mix, "circles") && strcmp(mix, "boxes"))) {
        fprintf(stderr, "planner_cost: bad arguments '%s %s', expected: N>0 [mixed|circles|boxes]\n",
                argc > 1 ? argv[1] : "", mix);
        return 2;
    }
    obstacle_table_clear(&table);
    for (uint8_t i = 0; i < PLANNER_MAX_OBSTACLES; i++) {
        int box = !strcmp(mix, "boxes") || (!strcmp(mix, "mixed") && (i & 1u));
        obstacle_t o = {true, (uint8_t)(box ? OBSTACLE_BOX : OBSTACLE_CIRCLE),
                        rnd_fx(1000, 11000), rnd_fx(-3000, 3000), rnd_fx(100, 500), 0};
        o.half_y_m = box ? rnd_fx(100, 500) : 0;
        obstacle_table_set(&table, i, &o);
    }
    for (long k = 0; k < n; k++) {
        fx_vec2_t pos = {(fx_t)(k * 65536 * 8 / n), (fx_t)((k % 97) * 1000 - 48000)};
        fx_unit_vec2_t dir = {0, 0};
        bool ok = planner_direction(&table, goal, 40 * 65536, 65536, pos, &dir);
        follower_step(&fp, FOLLOW_PRACTICAL, ok, dir, (fx_t)(k * 37), 9 * 65536 - pos.x, &out);
        got += out.v_left_mps & 1;
    }
    printf("%ld calls, checksum %ld\n", n, got);
    return 0;
}
