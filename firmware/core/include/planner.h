/*
 * planner.h - potential-field planner, paper eqs. (8)-(11), over an obstacle
 * table.
 *
 * P(x,y) = w_g P_g + w_o sum_i P_o,i, P_g = 1/d_g (8), P_o,i = -1/d_o,i (9),
 * d_o,i the distance from the robot to the nearest point of obstacle i.
 * Sign correction (design NOTES.md section 2): with these signs +grad P points
 * toward the goal and away from the obstacles, so the robot follows +grad P,
 * not the printed -grad P of eq. (11).
 *
 * Only the direction of grad P is used (eq. 12 normalises it), so the planner
 * returns a unit vector; internally the terms w/d^2 span many decades and are
 * summed in block floating point (see planner.c).
 */
#ifndef SWIPENAV_PLANNER_H
#define SWIPENAV_PLANNER_H

#include <stdbool.h>
#include <stdint.h>

#include "fx.h"

#define PLANNER_MAX_OBSTACLES 32u

typedef enum { OBSTACLE_CIRCLE = 0, OBSTACLE_BOX = 1 } obstacle_shape_t;

typedef struct {
    bool used;
    uint8_t shape;     /* obstacle_shape_t */
    fx_t x_m, y_m;     /* centre */
    fx_t half_x_m;     /* circle: radius; box: half width along x */
    fx_t half_y_m;     /* box: half height along y; circle: 0 */
} obstacle_t;

typedef struct {
    obstacle_t entry[PLANNER_MAX_OBSTACLES];
    uint8_t count;     /* number of used entries */
} obstacle_table_t;

typedef struct { fx_t x, y; } fx_vec2_t;           /* Q16.16 */
typedef struct { fx_unit_t x, y; } fx_unit_vec2_t; /* Q2.30, norm 1 */

void obstacle_table_clear(obstacle_table_t *table);
/* index < PLANNER_MAX_OBSTACLES (checked by the caller); overwrites. */
void obstacle_table_set(obstacle_table_t *table, uint8_t index, const obstacle_t *obstacle);
/* false if the entry was not used (nothing changes). */
bool obstacle_table_remove(obstacle_table_t *table, uint8_t index);

/* Distance [m, Q16.16] from p to the nearest point of the obstacle (0 inside),
 * and the unit vector pointing from that nearest point to p (away from the
 * obstacle; from the centre when p is inside). */
fx_t obstacle_distance(const obstacle_t *obstacle, fx_vec2_t p, fx_unit_vec2_t *away);

/* Unit direction of +grad P at pos. Returns false (dir untouched) when grad P
 * is zero or undefined (pos on the goal). */
bool planner_direction(const obstacle_table_t *table, fx_vec2_t goal, fx_t w_g,
                       fx_t w_o, fx_vec2_t pos, fx_unit_vec2_t *dir);

#endif
