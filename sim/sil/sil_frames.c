/* SPDX-License-Identifier: MIT */
/*
 * sil_frames.c - see sil_frames.h. Physical values are scaled to the DBC's
 * raw integers here (sim code: doubles allowed) and range-checked with the
 * codec's *_is_in_range helpers before packing.
 */
#include "sil_frames.h"

#include <math.h>
#include <string.h>

#include "swipenav_can.h"

static uint16_t can_id(uint8_t node_id, unsigned command_id)
{
    return (uint16_t)(((unsigned)node_id << 5) | command_id);
}

/* round(v / scale) into [lo, hi]; -1 outside. */
static int to_raw(double v, double scale, double lo, double hi, long *out)
{
    double r;
    if (!isfinite(v)) return -1;
    r = floor(v / scale + 0.5);
    if (r < lo || r > hi) return -1;
    *out = (long)r;
    return 0;
}

static int finish(int n, uint8_t node_id, unsigned command_id, const uint8_t *buf, can_frame_t *out)
{
    if (n < 0 || n > 8) return -1;
    memset(out, 0, sizeof *out);
    out->id = can_id(node_id, command_id);
    out->dlc = (uint8_t)n;
    memcpy(out->data, buf, (size_t)n);
    return 0;
}

int sil_frame_set_goal(uint8_t node_id, double x_m, double y_m, can_frame_t *out)
{
    struct swipenav_can_set_goal_t m;
    uint8_t buf[8];
    long x, y;
    if (to_raw(x_m, 0.001, -32768.0, 32767.0, &x) || to_raw(y_m, 0.001, -32768.0, 32767.0, &y)) return -1;
    swipenav_can_set_goal_init(&m);
    m.goal_x = (int16_t)x;
    m.goal_y = (int16_t)y;
    if (!swipenav_can_set_goal_goal_x_is_in_range(m.goal_x) ||
        !swipenav_can_set_goal_goal_y_is_in_range(m.goal_y)) return -1;
    return finish(swipenav_can_set_goal_pack(buf, &m, sizeof buf), node_id,
                  SWIPENAV_CAN_SET_GOAL_FRAME_ID, buf, out);
}

int sil_frame_obstacle_set(uint8_t node_id, uint8_t index, uint8_t shape, double x_m, double y_m,
                           double half_x_m, double half_y_m, can_frame_t *out)
{
    struct swipenav_can_obstacle_set_t m;
    uint8_t buf[8];
    long x, y, hx, hy;
    if (to_raw(x_m, 0.001, -32768.0, 32767.0, &x) || to_raw(y_m, 0.001, -32768.0, 32767.0, &y) ||
        to_raw(half_x_m, 0.001, 0.0, 4095.0, &hx) || to_raw(half_y_m, 0.001, 0.0, 4095.0, &hy)) return -1;
    swipenav_can_obstacle_set_init(&m);
    m.index = index;
    m.shape = shape;
    m.x = (int16_t)x;
    m.y = (int16_t)y;
    m.half_x = (uint16_t)hx;
    m.half_y = (uint16_t)hy;
    if (!swipenav_can_obstacle_set_index_is_in_range(m.index) ||
        !swipenav_can_obstacle_set_shape_is_in_range(m.shape) ||
        !swipenav_can_obstacle_set_x_is_in_range(m.x) || !swipenav_can_obstacle_set_y_is_in_range(m.y) ||
        !swipenav_can_obstacle_set_half_x_is_in_range(m.half_x) ||
        !swipenav_can_obstacle_set_half_y_is_in_range(m.half_y)) return -1;
    return finish(swipenav_can_obstacle_set_pack(buf, &m, sizeof buf), node_id,
                  SWIPENAV_CAN_OBSTACLE_SET_FRAME_ID, buf, out);
}

int sil_frame_command(uint8_t node_id, uint8_t command, uint8_t follow_mode, can_frame_t *out)
{
    struct swipenav_can_command_t m;
    uint8_t buf[8];
    swipenav_can_command_init(&m);
    m.command = command;
    m.follow_mode = follow_mode;
    if (!swipenav_can_command_command_is_in_range(m.command) ||
        !swipenav_can_command_follow_mode_is_in_range(m.follow_mode)) return -1;
    return finish(swipenav_can_command_pack(buf, &m, sizeof buf), node_id,
                  SWIPENAV_CAN_COMMAND_FRAME_ID, buf, out);
}

int sil_frame_set_weights(uint8_t node_id, int set_w_o, double w_o, int set_w_g, double w_g,
                          can_frame_t *out)
{
    struct swipenav_can_set_weights_t m;
    uint8_t buf[8];
    long o = 0, g = 0;
    if ((set_w_o && to_raw(w_o, 0.001, 0.0, 65535.0, &o)) ||
        (set_w_g && to_raw(w_g, 0.01, 0.0, 65535.0, &g))) return -1;
    swipenav_can_set_weights_init(&m);
    m.w_o = (uint16_t)o;
    m.w_g = (uint16_t)g;
    m.set_w_o = set_w_o ? 1u : 0u;
    m.set_w_g = set_w_g ? 1u : 0u;
    if ((set_w_o && !swipenav_can_set_weights_w_o_is_in_range(m.w_o)) ||
        (set_w_g && !swipenav_can_set_weights_w_g_is_in_range(m.w_g))) return -1;
    return finish(swipenav_can_set_weights_pack(buf, &m, sizeof buf), node_id,
                  SWIPENAV_CAN_SET_WEIGHTS_FRAME_ID, buf, out);
}

int sil_frame_heartbeat(uint8_t node_id, uint8_t counter, can_frame_t *out)
{
    struct swipenav_can_heartbeat_t m;
    uint8_t buf[8];
    swipenav_can_heartbeat_init(&m);
    m.counter = counter;
    return finish(swipenav_can_heartbeat_pack(buf, &m, sizeof buf), node_id,
                  SWIPENAV_CAN_HEARTBEAT_FRAME_ID, buf, out);
}
