/* SPDX-License-Identifier: MIT */
/*
 * robot_internal.h - functions shared by robot.c (control, state machine)
 * and robot_can.c (command decoding, telemetry). Not part of the API.
 */
#ifndef SWIPENAV_ROBOT_INTERNAL_H
#define SWIPENAV_ROBOT_INTERNAL_H

#include <stdbool.h>
#include <stdint.h>

#include "robot.h"

/* 11-bit bus id of one of this node's frames: (node_id << 5) | command_id. */
uint16_t robot_bus_id(const robot_t *robot, uint32_t command_id);
/* Hand a frame to the port; counts refusals in tx_dropped. */
void robot_send(robot_t *robot, uint32_t command_id, const uint8_t *data, uint8_t dlc);

/* Telemetry frames (robot_can.c). */
void robot_send_status(robot_t *robot);
void robot_send_pose(robot_t *robot);
void robot_send_velocity(robot_t *robot);
void robot_send_bus_health(robot_t *robot);
void robot_send_nav_status(robot_t *robot);
void robot_send_firmware_info(robot_t *robot);
/* One tick of the held command's wait for its Authenticator (robot_can.c). */
void robot_auth_tick(robot_t *robot);
/* The DBC ranges and cross-field rules of SetNavParams. */
bool robot_nav_params_valid(const nav_params_t *p);

/* Accepted commands (robot.c). */
void robot_do_start(robot_t *robot, follow_mode_t mode_or_0);
void robot_do_stop(robot_t *robot);
void robot_do_reset(robot_t *robot);
void robot_heartbeat_received(robot_t *robot);

/* Q16.16 <-> DBC raw value with a decimal scale: raw = round(v * per_unit),
 * v = raw / per_unit (per_unit = 1000 for 0.001, 100 for 0.01, ...). */
int32_t robot_fx_to_raw(fx_t v, int32_t per_unit);
fx_t robot_raw_to_fx(int32_t raw, int32_t per_unit);

#endif
