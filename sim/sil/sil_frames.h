/* SPDX-License-Identifier: MIT */
/*
 * sil_frames.h - operator frames built in C with the generated codec
 * (firmware/protocol/swipenav_can.h): for the tick benchmark and the SIL
 * tests. Values are physical (m, weights); the id is (node << 5) | command id.
 * Each returns 0, or -1 when a value is outside the DBC range.
 */
#ifndef SWIPENAV_SIM_SIL_FRAMES_H
#define SWIPENAV_SIM_SIL_FRAMES_H

#include <stdint.h>

#include "hal.h"

int sil_frame_set_goal(uint8_t node_id, double x_m, double y_m, can_frame_t *out);
/* shape 0 circle (radius half_x, half_y 0), 1 box */
int sil_frame_obstacle_set(uint8_t node_id, uint8_t index, uint8_t shape, double x_m, double y_m,
                           double half_x_m, double half_y_m, can_frame_t *out);
/* command 1 start, 2 stop, 3 reset; follow_mode 0 keep, 1 paper, 2 practical */
int sil_frame_command(uint8_t node_id, uint8_t command, uint8_t follow_mode, can_frame_t *out);
/* set_w_o / set_w_g select which weight changes */
int sil_frame_set_weights(uint8_t node_id, int set_w_o, double w_o, int set_w_g, double w_g,
                          can_frame_t *out);
int sil_frame_heartbeat(uint8_t node_id, uint8_t counter, can_frame_t *out);

/* command id (lower 5 bits) and node id (upper 6 bits) of a bus id */
#define SIL_FRAME_COMMAND_ID(id) ((unsigned)(id) & 0x1Fu)
#define SIL_FRAME_NODE_ID(id) (((unsigned)(id) >> 5) & 0x3Fu)

#endif
