/* SPDX-License-Identifier: MIT */
/*
 * robot_can.c - the CAN side of the core: decoding and checking every
 * command of protocol/swipenav.dbc (through the cantools-generated codec:
 * *_unpack, *_is_in_range, *_pack; never the double *_is_in_phys_range), the
 * CommandReject answer, and the telemetry frames.
 *
 * Rule: a command is fully checked before anything changes. Checks, in this
 * order: DLC == the DBC length (bad_length), then the signals in DBC order
 * (bad_index for obstacle indices, unknown_command for Command.command,
 * out_of_range for the others), then the semantic checks (nothing_selected,
 * removing an empty entry: bad_index, start without goal:
 * not_allowed_in_state). A rejected command changes only reject_count (and
 * tx_dropped if the reject frame did not fit in the TX queue).
 *
 * Bus ids: (node_id << 5) | command_id; command ids are the generated
 * *_FRAME_ID macros (the DBC lists node 0's ids).
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "robot.h"
#include "robot_assert.h"
#include "robot_internal.h"
#include "swipenav_can.h"
#include "swipenav_dbc_hash.h"
#include "version.h"

#define NODE_SHIFT 5u
#define COMMAND_ID_MASK 0x1Fu
#define SIGNAL_NONE 255u

/* Signal indices in DBC order, reported in CommandReject.signal. */
enum { SIG_SW_W_O = 0, SIG_SW_W_G = 1, SIG_SW_SET_W_O = 2, SIG_SW_SET_W_G = 3 };
enum { SIG_SG_X = 0, SIG_SG_Y = 1 };
enum { SIG_OS_INDEX = 0, SIG_OS_SHAPE = 1, SIG_OS_X = 2, SIG_OS_Y = 3, SIG_OS_HALF_X = 4, SIG_OS_HALF_Y = 5 };
enum { SIG_OR_INDEX = 0, SIG_OR_ALL = 1 };
enum { SIG_CMD_COMMAND = 0, SIG_CMD_FOLLOW_MODE = 1 };
enum { SIG_NP_BODY_RADIUS = 0, SIG_NP_MARGIN = 1, SIG_NP_TARGET = 2, SIG_NP_W_O_MIN = 3, SIG_NP_W_O_MAX = 4,
       SIG_NP_SET_BODY = 5, SIG_NP_SET_MARGIN = 6, SIG_NP_SET_TARGET = 7, SIG_NP_SET_BOUNDS = 8 };

/* ------------------------------------------------------------- helpers */

uint16_t robot_bus_id(const robot_t *robot, uint32_t command_id)
{
    return (uint16_t)(((uint32_t)robot->cfg.node_id << NODE_SHIFT) | (command_id & COMMAND_ID_MASK));
}

void robot_send(robot_t *robot, uint32_t command_id, const uint8_t *data, uint8_t dlc)
{
    /* an initializer and a byte loop instead of memset/memcpy: the port is
     * built freestanding, where those are library calls, and this runs in
     * the 1 kHz tick. dlc is at most 8 (hal.h). */
    can_frame_t f = { 0, 0, { 0 } };
    uint8_t i;
    f.id = robot_bus_id(robot, command_id);
    f.dlc = dlc;
    for (i = 0; i < dlc && i < 8u; i++) {
        f.data[i] = data[i];
    }
    if (!robot->hal.can_send(robot->hal.ctx, &f)) {
        robot->tx_dropped++;
    }
}

int32_t robot_fx_to_raw(fx_t v, int32_t per_unit)
{
    /* |v * per_unit| <= 2^31 * 1e4 < 2^45: fits int64 */
    const int64_t p = (int64_t)v * per_unit;
    if (p >= 0) {
        return (int32_t)((p + 32768) / 65536);
    }
    return (int32_t) - ((-p + 32768) / 65536);
}

fx_t robot_raw_to_fx(int32_t raw, int32_t per_unit)
{
    const int64_t p = (int64_t)raw * 65536;
    const int32_t half = per_unit / 2;
    if (p >= 0) {
        return (fx_t)((p + half) / per_unit);
    }
    return (fx_t) - ((-p + half) / per_unit);
}

static int16_t sat16(int32_t v)
{
    if (v > INT16_MAX) {
        return INT16_MAX;
    }
    if (v < INT16_MIN) {
        return INT16_MIN;
    }
    return (int16_t)v;
}

static uint16_t satu16(int32_t v, int32_t max)
{
    if (v < 0) {
        return 0;
    }
    if (v > max) {
        return (uint16_t)max;
    }
    return (uint16_t)v;
}

static void send_reject(robot_t *robot, uint32_t command_id, reject_reason_t reason,
                        uint8_t signal, uint8_t dlc)
{
    struct swipenav_can_command_reject_t m;
    uint8_t buf[SWIPENAV_CAN_COMMAND_REJECT_LENGTH];
    (void)swipenav_can_command_reject_init(&m);
    m.rejected_id = (uint8_t)(command_id & COMMAND_ID_MASK);
    m.reason = (uint8_t)reason;
    m.signal = signal;
    m.length = (uint8_t)(dlc > 8u ? 8u : dlc); /* hal.h: dlc is 0..8 */
    robot->reject_count = (uint8_t)(robot->reject_count + 1u);
    if (swipenav_can_command_reject_pack(buf, &m, sizeof(buf)) == (int)sizeof(buf)) {
        robot_send(robot, SWIPENAV_CAN_COMMAND_REJECT_FRAME_ID, buf, (uint8_t)sizeof(buf));
    }
}

static uint32_t cmd_of(const can_frame_t *f)
{
    return (uint32_t)f->id & COMMAND_ID_MASK;
}

/* ------------------------------------------------------------- commands */

/* Each handler returns 0 when accepted (and applied), or sets *reason and
 * *signal and returns -1 without touching the robot. */

static int on_set_weights(robot_t *robot, const can_frame_t *f, reject_reason_t *reason, uint8_t *signal)
{
    struct swipenav_can_set_weights_t m;
    (void)swipenav_can_set_weights_unpack(&m, f->data, f->dlc);
    /* An unselected weight's value is ignored (DBC comment: w_g "must be at
     * least 0.01 when set_w_g is 1"), so it is range-checked only when set. */
    if (m.set_w_o != 0u && !swipenav_can_set_weights_w_o_is_in_range(m.w_o)) {
        *reason = REJECT_OUT_OF_RANGE;
        *signal = SIG_SW_W_O;
        return -1;
    }
    if (m.set_w_g != 0u && !swipenav_can_set_weights_w_g_is_in_range(m.w_g)) {
        *reason = REJECT_OUT_OF_RANGE;
        *signal = SIG_SW_W_G;
        return -1;
    }
    if (!swipenav_can_set_weights_set_w_o_is_in_range(m.set_w_o)) {
        *reason = REJECT_OUT_OF_RANGE;
        *signal = SIG_SW_SET_W_O;
        return -1;
    }
    if (!swipenav_can_set_weights_set_w_g_is_in_range(m.set_w_g)) {
        *reason = REJECT_OUT_OF_RANGE;
        *signal = SIG_SW_SET_W_G;
        return -1;
    }
    if (m.set_w_o == 0u && m.set_w_g == 0u) {
        *reason = REJECT_NOTHING_SELECTED;
        *signal = SIGNAL_NONE;
        return -1;
    }
    /* Staged: applied at the next planner step (robot.c), then Status. */
    if (m.set_w_o != 0u) {
        robot->staged_w_o = robot_raw_to_fx(m.w_o, 1000);
        robot->staged |= ROBOT_STAGED_W_O;
    }
    if (m.set_w_g != 0u) {
        robot->staged_w_g = robot_raw_to_fx(m.w_g, 100);
        robot->staged |= ROBOT_STAGED_W_G;
    }
    return 0;
}

static int on_set_goal(robot_t *robot, const can_frame_t *f, reject_reason_t *reason, uint8_t *signal)
{
    struct swipenav_can_set_goal_t m;
    (void)swipenav_can_set_goal_unpack(&m, f->data, f->dlc);
    if (!swipenav_can_set_goal_goal_x_is_in_range(m.goal_x)) {
        *reason = REJECT_OUT_OF_RANGE;
        *signal = SIG_SG_X;
        return -1;
    }
    if (!swipenav_can_set_goal_goal_y_is_in_range(m.goal_y)) {
        *reason = REJECT_OUT_OF_RANGE;
        *signal = SIG_SG_Y;
        return -1;
    }
    robot->goal_x_m = robot_raw_to_fx(m.goal_x, 1000);
    robot->goal_y_m = robot_raw_to_fx(m.goal_y, 1000);
    robot->goal_set = true;
    nav_request_plan(&robot->nav);
    return 0;
}

static int on_obstacle_set(robot_t *robot, const can_frame_t *f, reject_reason_t *reason, uint8_t *signal)
{
    struct swipenav_can_obstacle_set_t m;
    obstacle_t ob;
    (void)swipenav_can_obstacle_set_unpack(&m, f->data, f->dlc);
    if (!swipenav_can_obstacle_set_index_is_in_range(m.index) || m.index >= PLANNER_MAX_OBSTACLES) {
        *reason = REJECT_BAD_INDEX;
        *signal = SIG_OS_INDEX;
        return -1;
    }
    if (!swipenav_can_obstacle_set_shape_is_in_range(m.shape)) {
        *reason = REJECT_OUT_OF_RANGE;
        *signal = SIG_OS_SHAPE;
        return -1;
    }
    if (!swipenav_can_obstacle_set_x_is_in_range(m.x)) {
        *reason = REJECT_OUT_OF_RANGE;
        *signal = SIG_OS_X;
        return -1;
    }
    if (!swipenav_can_obstacle_set_y_is_in_range(m.y)) {
        *reason = REJECT_OUT_OF_RANGE;
        *signal = SIG_OS_Y;
        return -1;
    }
    if (!swipenav_can_obstacle_set_half_x_is_in_range(m.half_x)) {
        *reason = REJECT_OUT_OF_RANGE;
        *signal = SIG_OS_HALF_X;
        return -1;
    }
    /* DBC: a circle (shape 0) has radius half_x and half_y must be 0. */
    if (!swipenav_can_obstacle_set_half_y_is_in_range(m.half_y) ||
        (m.shape == (uint8_t)OBSTACLE_CIRCLE && m.half_y != 0u)) {
        *reason = REJECT_OUT_OF_RANGE;
        *signal = SIG_OS_HALF_Y;
        return -1;
    }
    (void)memset(&ob, 0, sizeof(ob));
    ob.used = true;
    ob.shape = m.shape;
    ob.x_m = robot_raw_to_fx(m.x, 1000);
    ob.y_m = robot_raw_to_fx(m.y, 1000);
    ob.half_x_m = robot_raw_to_fx(m.half_x, 1000);
    ob.half_y_m = robot_raw_to_fx(m.half_y, 1000);
    obstacle_table_set(&robot->obstacles, m.index, &ob);
    nav_sense_forget(&robot->sense, m.index); /* sensed again at the next sense tick */
    nav_request_plan(&robot->nav);
    return 0;
}

static int on_obstacle_remove(robot_t *robot, const can_frame_t *f, reject_reason_t *reason, uint8_t *signal)
{
    struct swipenav_can_obstacle_remove_t m;
    (void)swipenav_can_obstacle_remove_unpack(&m, f->data, f->dlc);
    if (!swipenav_can_obstacle_remove_index_is_in_range(m.index) || m.index >= PLANNER_MAX_OBSTACLES) {
        *reason = REJECT_BAD_INDEX;
        *signal = SIG_OR_INDEX;
        return -1;
    }
    if (!swipenav_can_obstacle_remove_all_is_in_range(m.all)) {
        *reason = REJECT_OUT_OF_RANGE;
        *signal = SIG_OR_ALL;
        return -1;
    }
    if (m.all != 0u) {
        /* DBC: "all = 1 with index 0: clear the whole table". */
        if (m.index != 0u) {
            *reason = REJECT_BAD_INDEX;
            *signal = SIG_OR_INDEX;
            return -1;
        }
        obstacle_table_clear(&robot->obstacles);
        robot->sense.near = 0u;
        robot->sense.clearance_m = NAV_CLEARANCE_NONE_M;
        nav_request_plan(&robot->nav);
        return 0;
    }
    if (!robot->obstacles.entry[m.index].used) {
        *reason = REJECT_BAD_INDEX; /* removing an empty entry */
        *signal = SIG_OR_INDEX;
        return -1;
    }
    (void)obstacle_table_remove(&robot->obstacles, m.index);
    nav_sense_forget(&robot->sense, m.index);
    nav_request_plan(&robot->nav);
    return 0;
}

static int on_command(robot_t *robot, const can_frame_t *f, reject_reason_t *reason, uint8_t *signal)
{
    struct swipenav_can_command_t m;
    (void)swipenav_can_command_unpack(&m, f->data, f->dlc);
    if (!swipenav_can_command_command_is_in_range(m.command)) {
        *reason = REJECT_UNKNOWN_COMMAND;
        *signal = SIG_CMD_COMMAND;
        return -1;
    }
    if (!swipenav_can_command_follow_mode_is_in_range(m.follow_mode)) {
        *reason = REJECT_OUT_OF_RANGE;
        *signal = SIG_CMD_FOLLOW_MODE;
        return -1;
    }
    switch (m.command) {
    case SWIPENAV_CAN_COMMAND_COMMAND_START_CHOICE:
        if (!robot->goal_set || robot->state == ROBOT_STATE_FAULT) {
            *reason = REJECT_NOT_ALLOWED_IN_STATE;
            *signal = SIGNAL_NONE;
            return -1;
        }
        robot_do_start(robot, (follow_mode_t)m.follow_mode);
        return 0;
    case SWIPENAV_CAN_COMMAND_COMMAND_STOP_CHOICE:
        robot_do_stop(robot);
        return 0;
    case SWIPENAV_CAN_COMMAND_COMMAND_INFO_CHOICE:
        robot->info_now = true; /* FirmwareInfo at the end of this tick */
        return 0;
    default: /* SWIPENAV_CAN_COMMAND_COMMAND_RESET_CHOICE, by the range check */
        robot_do_reset(robot);
        return 0;
    }
}

static int on_heartbeat(robot_t *robot, const can_frame_t *f, reject_reason_t *reason, uint8_t *signal)
{
    struct swipenav_can_heartbeat_t m;
    (void)swipenav_can_heartbeat_unpack(&m, f->data, f->dlc);
    if (!swipenav_can_heartbeat_counter_is_in_range(m.counter)) {
        *reason = REJECT_OUT_OF_RANGE;
        *signal = 0;
        return -1;
    }
    robot_heartbeat_received(robot);
    return 0;
}

/* SetNavParams: each selected field range-checked (the DBC limits), then
 * the cross-field rules on the result (margin <= target: reported on
 * clearance_target; w_o_min <= w_o_max: on w_o_max); applied at once. */
static int on_set_nav_params(robot_t *robot, const can_frame_t *f, reject_reason_t *reason, uint8_t *signal)
{
    struct swipenav_can_set_nav_params_t m;
    nav_params_t p = robot->nav_params;
    (void)swipenav_can_set_nav_params_unpack(&m, f->data, f->dlc);
    if (m.set_body_radius != 0u && !swipenav_can_set_nav_params_body_radius_is_in_range(m.body_radius)) {
        *signal = SIG_NP_BODY_RADIUS;
    } else if (m.set_clearance_margin != 0u &&
               !swipenav_can_set_nav_params_clearance_margin_is_in_range(m.clearance_margin)) {
        *signal = SIG_NP_MARGIN;
    } else if (m.set_clearance_target != 0u &&
               !swipenav_can_set_nav_params_clearance_target_is_in_range(m.clearance_target)) {
        *signal = SIG_NP_TARGET;
    } else if (m.set_w_o_bounds != 0u && !swipenav_can_set_nav_params_w_o_min_is_in_range(m.w_o_min)) {
        *signal = SIG_NP_W_O_MIN;
    } else if (m.set_w_o_bounds != 0u && !swipenav_can_set_nav_params_w_o_max_is_in_range(m.w_o_max)) {
        *signal = SIG_NP_W_O_MAX;
    } else {
        *signal = SIGNAL_NONE;
    }
    if (*signal != SIGNAL_NONE) {
        *reason = REJECT_OUT_OF_RANGE;
        return -1;
    }
    if (m.set_body_radius == 0u && m.set_clearance_margin == 0u && m.set_clearance_target == 0u &&
        m.set_w_o_bounds == 0u) {
        *reason = REJECT_NOTHING_SELECTED;
        return -1;
    }
    if (m.set_body_radius != 0u) {
        p.body_radius_m = robot_raw_to_fx(m.body_radius, 1000);
    }
    if (m.set_clearance_margin != 0u) {
        p.margin_m = robot_raw_to_fx(m.clearance_margin, 1000);
    }
    if (m.set_clearance_target != 0u) {
        p.target_m = robot_raw_to_fx(m.clearance_target, 1000);
    }
    if (m.set_w_o_bounds != 0u) {
        p.w_o_min = robot_raw_to_fx(m.w_o_min, 20);
        p.w_o_max = robot_raw_to_fx(m.w_o_max, 20);
    }
    if (p.target_m < p.margin_m) {
        *reason = REJECT_OUT_OF_RANGE;
        *signal = SIG_NP_TARGET;
        return -1;
    }
    if (p.w_o_min > p.w_o_max) {
        *reason = REJECT_OUT_OF_RANGE;
        *signal = SIG_NP_W_O_MAX;
        return -1;
    }
    robot->nav_params = p;
    if (m.set_body_radius != 0u || m.set_clearance_margin != 0u || m.set_clearance_target != 0u) {
        nav_request_plan(&robot->nav); /* the plan's inflation changed (section 4); the w_o bounds do not */
    }
    return 0;
}

typedef int (*command_handler_t)(robot_t *, const can_frame_t *, reject_reason_t *, uint8_t *);

typedef struct {
    uint32_t id;
    uint8_t length;
    command_handler_t handler;
} command_entry_t;


/* The table entry of a host -> robot command id, NULL for any other id. */
static const command_entry_t *find_command(uint32_t cmd)
{
    static const command_entry_t commands[] = {
        { SWIPENAV_CAN_SET_WEIGHTS_FRAME_ID, SWIPENAV_CAN_SET_WEIGHTS_LENGTH, on_set_weights },
        { SWIPENAV_CAN_SET_GOAL_FRAME_ID, SWIPENAV_CAN_SET_GOAL_LENGTH, on_set_goal },
        { SWIPENAV_CAN_OBSTACLE_SET_FRAME_ID, SWIPENAV_CAN_OBSTACLE_SET_LENGTH, on_obstacle_set },
        { SWIPENAV_CAN_OBSTACLE_REMOVE_FRAME_ID, SWIPENAV_CAN_OBSTACLE_REMOVE_LENGTH, on_obstacle_remove },
        { SWIPENAV_CAN_COMMAND_FRAME_ID, SWIPENAV_CAN_COMMAND_LENGTH, on_command },
        { SWIPENAV_CAN_HEARTBEAT_FRAME_ID, SWIPENAV_CAN_HEARTBEAT_LENGTH, on_heartbeat },
        { SWIPENAV_CAN_SET_NAV_PARAMS_FRAME_ID, SWIPENAV_CAN_SET_NAV_PARAMS_LENGTH, on_set_nav_params },
    };
    size_t i;
    for (i = 0; i < sizeof(commands) / sizeof(commands[0]); i++) {
        if (commands[i].id == cmd) {
            return &commands[i];
        }
    }
    return NULL;
}

/* Handle a command frame as an open robot does: the DLC and the handler's
 * checks, a CommandReject on failure. */
static void dispatch_command(robot_t *robot, const command_entry_t *c, const can_frame_t *frame)
{
    reject_reason_t reason = REJECT_BAD_LENGTH;
    uint8_t signal = SIGNAL_NONE;
    ROBOT_ASSERT(c != NULL);
    if (frame->dlc != c->length || c->handler(robot, frame, &reason, &signal) != 0) {
        send_reject(robot, c->id, reason, signal, frame->dlc);
    }
}

static void send_auth_reject(robot_t *robot, const auth_reject_t *r)
{
    send_reject(robot, r->command_id, (reject_reason_t)r->reason, r->signal, r->dlc);
}

/* AuthSyncRequest: answer with the freshness value and its MAC over the
 * host's nonce (docs/security.md). Not authenticated: it changes nothing. */
static void on_auth_sync_request(robot_t *robot, const can_frame_t *f)
{
    uint8_t out[SWIPENAV_CAN_AUTH_SYNC_LENGTH];
    if (f->dlc != SWIPENAV_CAN_AUTH_SYNC_REQUEST_LENGTH) {
        send_reject(robot, SWIPENAV_CAN_AUTH_SYNC_REQUEST_FRAME_ID, REJECT_BAD_LENGTH, SIGNAL_NONE, f->dlc);
        return;
    }
    auth_sync_answer(&robot->auth, (uint8_t)robot->cfg.node_id, (uint8_t)SWIPENAV_CAN_AUTH_SYNC_FRAME_ID,
                     f->data, out);
    robot_send(robot, SWIPENAV_CAN_AUTH_SYNC_FRAME_ID, out, (uint8_t)sizeof(out));
}

void robot_on_can_frame(robot_t *robot, const can_frame_t *frame)
{
    /* a NULL robot or frame is the caller's bug, not bus noise */
    ROBOT_ASSERT(robot != NULL && frame != NULL);
    if (frame->id > 0x7FFu) {
        return; /* not an 11-bit id: bus input, ignored */
    }
    if ((uint32_t)(frame->id >> NODE_SHIFT) != robot->cfg.node_id) {
        return; /* another node's frame */
    }
    const uint32_t cmd = (uint32_t)frame->id & COMMAND_ID_MASK;
    if (cmd == SWIPENAV_CAN_AUTH_SYNC_REQUEST_FRAME_ID) {
        on_auth_sync_request(robot, frame);
        return;
    }
    const command_entry_t *c = find_command(cmd);
    if (!robot->auth.provisioned) {
        /* open robot: commands apply at once, Authenticators are ignored */
        if (c != NULL) {
            dispatch_command(robot, c, frame);
        }
        return;
    }
    if (c != NULL) {
        auth_reject_t dropped;
        if (auth_hold(&robot->auth, frame, &dropped)) {
            send_auth_reject(robot, &dropped);
        }
        return;
    }
    if (cmd == SWIPENAV_CAN_AUTHENTICATOR_FRAME_ID) {
        can_frame_t held;
        auth_reject_t r;
        if (auth_check(&robot->auth, (uint8_t)robot->cfg.node_id, frame, robot->hal.freshness_store,
                       robot->hal.ctx, &held, &r) == AUTH_ACCEPT) {
            dispatch_command(robot, find_command(cmd_of(&held)), &held); /* only commands are held */
        } else {
            send_auth_reject(robot, &r);
        }
    }
    /* unknown command id, or a robot -> host frame (Status, Pose, ...): ignored */
}

void robot_auth_tick(robot_t *robot)
{
    auth_reject_t r;
    if (auth_tick(&robot->auth, &r)) {
        send_auth_reject(robot, &r);
    }
}

/* ------------------------------------------------------------- telemetry */

void robot_send_status(robot_t *robot)
{
    /* zeroed by the initializer (what swipenav_can_status_init() does,
     * without its memset call in the 1 kHz tick) */
    struct swipenav_can_status_t m = { 0 };
    uint8_t buf[SWIPENAV_CAN_STATUS_LENGTH];
    m.state = (uint8_t)robot->state;
    m.follow_mode = (uint8_t)robot->follow_mode;
    m.heartbeat_ok = robot->heartbeat_ok ? 1u : 0u;
    m.watchdog_armed = robot->watchdog_armed ? 1u : 0u;
    m.w_o = satu16(robot_fx_to_raw(robot->w_o, 1000), 50000);
    m.obstacle_count = robot->obstacles.count;
    m.unreachable_reason = robot->state == ROBOT_STATE_UNREACHABLE ? robot->nav.reason : 0u;
    m.fault_heartbeat_lost = (robot->faults & ROBOT_FAULT_HEARTBEAT_LOST) ? 1u : 0u;
    m.fault_can_error = (robot->faults & ROBOT_FAULT_CAN_ERROR) ? 1u : 0u;
    m.fault_can_bus_off = (robot->faults & ROBOT_FAULT_CAN_BUS_OFF) ? 1u : 0u;
    m.fault_rx_overflow = (robot->faults & ROBOT_FAULT_RX_OVERFLOW) ? 1u : 0u;
    m.fault_drive_saturated = (robot->faults & ROBOT_FAULT_DRIVE_SATURATED) ? 1u : 0u;
    m.fault_stalled = (robot->faults & ROBOT_FAULT_STALLED) ? 1u : 0u;
    m.fault_watchdog_reset = (robot->faults & ROBOT_FAULT_WATCHDOG_RESET) ? 1u : 0u;
    m.auth_open = (uint8_t)(robot->auth.provisioned ? 0u : 1u);
    m.reject_count = robot->reject_count;
    m.w_g = satu16(robot_fx_to_raw(robot->w_g, 100), 50000);
    if (swipenav_can_status_pack(buf, &m, sizeof(buf)) == (int)sizeof(buf)) {
        robot_send(robot, SWIPENAV_CAN_STATUS_FRAME_ID, buf, (uint8_t)sizeof(buf));
    }
}

void robot_send_pose(robot_t *robot)
{
    /* zeroed by the initializer (what swipenav_can_pose_init() does,
     * without its memset call in the 1 kHz tick) */
    struct swipenav_can_pose_t m = { 0 };
    uint8_t buf[SWIPENAV_CAN_POSE_LENGTH];
    m.x = sat16(robot_fx_to_raw(robot->odo.x_m, 1000));
    m.y = sat16(robot_fx_to_raw(robot->odo.y_m, 1000));
    m.theta = sat16(robot_fx_to_raw(robot->odo.theta_rad, 10000));
    m.stamp_ms = (uint16_t)(robot->time_ms & 0xFFFFu);
    if (swipenav_can_pose_pack(buf, &m, sizeof(buf)) == (int)sizeof(buf)) {
        robot_send(robot, SWIPENAV_CAN_POSE_FRAME_ID, buf, (uint8_t)sizeof(buf));
    }
}

void robot_send_velocity(robot_t *robot)
{
    /* zeroed by the initializer (what swipenav_can_velocity_init() does,
     * without its memset call in the 1 kHz tick) */
    struct swipenav_can_velocity_t m = { 0 };
    uint8_t buf[SWIPENAV_CAN_VELOCITY_LENGTH];
    m.v = sat16(robot_fx_to_raw(robot->odo.v_mps, 1000));
    m.omega = sat16(robot_fx_to_raw(robot->odo.omega_radps, 1000));
    m.wheel_r = sat16(robot_fx_to_raw(robot->odo.wheel_speed_r_radps, 100));
    m.wheel_l = sat16(robot_fx_to_raw(robot->odo.wheel_speed_l_radps, 100));
    if (swipenav_can_velocity_pack(buf, &m, sizeof(buf)) == (int)sizeof(buf)) {
        robot_send(robot, SWIPENAV_CAN_VELOCITY_FRAME_ID, buf, (uint8_t)sizeof(buf));
    }
}

void robot_send_bus_health(robot_t *robot)
{
    /* zeroed by the initializer (what swipenav_can_bus_health_init() does,
     * without its memset call in the 1 kHz tick) */
    struct swipenav_can_bus_health_t m = { 0 };
    uint8_t buf[SWIPENAV_CAN_BUS_HEALTH_LENGTH];
    m.tx_error_count = robot->can_health.tx_error_count;
    m.rx_error_count = robot->can_health.rx_error_count;
    m.bus_off_count = robot->can_health.bus_off_count;
    m.rx_dropped = robot->can_health.rx_dropped;
    if (swipenav_can_bus_health_pack(buf, &m, sizeof(buf)) == (int)sizeof(buf)) {
        robot_send(robot, SWIPENAV_CAN_BUS_HEALTH_FRAME_ID, buf, (uint8_t)sizeof(buf));
    }
}

void robot_send_nav_status(robot_t *robot)
{
    struct swipenav_can_nav_status_t m = { 0 };
    uint8_t buf[SWIPENAV_CAN_NAV_STATUS_LENGTH];
    const bool nav_on = robot->follow_mode == FOLLOW_ROBUST || robot->follow_mode == FOLLOW_AUTO;
    m.nav_state = robot->nav.state; /* paper / practical: off, or floor_hold */
    m.floor_active = robot->nav.floor_active ? 1u : 0u;
    m.waypoint_index = nav_on && robot->nav.have_path ? robot->nav.wp_index : 0u;
    m.waypoint_count = nav_on && robot->nav.have_path ? robot->nav.path.count : 0u;
    m.clearance = satu16(robot_fx_to_raw(robot->sense.clearance_m, 1000), 65535);
    m.clearance_target = satu16(robot_fx_to_raw(robot->nav_params.target_m, 1000), 2000);
    m.body_radius = satu16(robot_fx_to_raw(robot->nav_params.body_radius_m, 1000), 1000);
    m.escapes = robot->nav.escapes;
    m.plans = robot->nav.plans;
    if (swipenav_can_nav_status_pack(buf, &m, sizeof(buf)) == (int)sizeof(buf)) {
        robot_send(robot, SWIPENAV_CAN_NAV_STATUS_FRAME_ID, buf, (uint8_t)sizeof(buf));
    }
}

void robot_send_firmware_info(robot_t *robot)
{
    struct swipenav_can_firmware_info_t m = { 0 };
    uint8_t buf[SWIPENAV_CAN_FIRMWARE_INFO_LENGTH];
    m.dbc_hash = SWIPENAV_DBC_HASH;
    m.version_major = (uint8_t)SWIPENAV_FW_VERSION_MAJOR;
    m.version_minor = (uint8_t)SWIPENAV_FW_VERSION_MINOR;
    m.version_patch = (uint8_t)SWIPENAV_FW_VERSION_PATCH;
    m.build_id = robot->cfg.build_id;
    if (swipenav_can_firmware_info_pack(buf, &m, sizeof(buf)) == (int)sizeof(buf)) {
        robot_send(robot, SWIPENAV_CAN_FIRMWARE_INFO_FRAME_ID, buf, (uint8_t)sizeof(buf));
    }
}
