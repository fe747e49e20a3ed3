/*
 * scenario.c - built-in scenario of the QEMU boot test, see scenario.h.
 * Pure C over the core's public API (robot.h, planner.h) and the generated
 * codec: no register access, so the native build runs the very same code.
 */
#include "scenario.h"

#include <stddef.h>

#include "fmt.h"
#include "fxmath.h"
#include "planner.h"
#include "swipenav_can.h"

#define CMD_START 1u
#define CMD_RESET 3u
#define MODE_PAPER 1u

/* ---------------------------------------------------------------- HAL */
static bool hal_can_send(void *ctx, const can_frame_t *frame)
{
    scenario_t *s = ctx;
    return can_ring_push(&s->tx, frame);
}

static void hal_motor(void *ctx, fx_t right_v, fx_t left_v)
{
    scenario_t *s = ctx;
    loopback_plant_set_voltage(&s->plant, right_v, left_v);
    if (s->io->motor_hook != NULL) {
        s->io->motor_hook(s->io->ctx, right_v, left_v);
    }
}

static void hal_encoders(void *ctx, uint32_t *right, uint32_t *left)
{
    scenario_t *s = ctx;
    loopback_plant_encoders(&s->plant, right, left);
}

/* ---------------------------------------------------------------- frames */
static uint16_t cmd_id(uint32_t command_id)
{
    return (uint16_t)((SCENARIO_NODE_ID << 5) | command_id);
}

static void send(scenario_t *s, uint32_t command_id, const uint8_t *data, int len)
{
    can_frame_t f;
    f.id = cmd_id(command_id);
    f.dlc = (uint8_t)(len < 0 ? 0 : len);
    for (uint8_t i = 0u; i < 8u; i++) {
        f.data[i] = i < f.dlc ? data[i] : 0u;
    }
    (void)can_ring_push(&s->rx, &f);
}

static void send_weights(scenario_t *s, uint16_t w_o_milli, uint16_t w_g_centi, bool set_o, bool set_g)
{
    struct swipenav_can_set_weights_t m = {w_o_milli, w_g_centi, set_o ? 1u : 0u, set_g ? 1u : 0u};
    uint8_t d[8] = {0u};
    send(s, SWIPENAV_CAN_SET_WEIGHTS_FRAME_ID, d, swipenav_can_set_weights_pack(d, &m, sizeof d));
}

static void send_goal(scenario_t *s, int16_t x_mm, int16_t y_mm)
{
    struct swipenav_can_set_goal_t m = {x_mm, y_mm};
    uint8_t d[8] = {0u};
    send(s, SWIPENAV_CAN_SET_GOAL_FRAME_ID, d, swipenav_can_set_goal_pack(d, &m, sizeof d));
}

static void send_obstacle(scenario_t *s, uint8_t index, uint8_t shape, int16_t x_mm, int16_t y_mm,
                          uint16_t hx_mm, uint16_t hy_mm)
{
    struct swipenav_can_obstacle_set_t m = {index, shape, x_mm, y_mm, hx_mm, hy_mm};
    uint8_t d[8] = {0u};
    send(s, SWIPENAV_CAN_OBSTACLE_SET_FRAME_ID, d, swipenav_can_obstacle_set_pack(d, &m, sizeof d));
}

static void send_command(scenario_t *s, uint8_t command, uint8_t mode)
{
    struct swipenav_can_command_t m = {command, mode};
    uint8_t d[8] = {0u};
    send(s, SWIPENAV_CAN_COMMAND_FRAME_ID, d, swipenav_can_command_pack(d, &m, sizeof d));
}

static void send_heartbeat(scenario_t *s)
{
    struct swipenav_can_heartbeat_t m = {s->heartbeat_counter++};
    uint8_t d[8] = {0u};
    send(s, SWIPENAV_CAN_HEARTBEAT_FRAME_ID, d, swipenav_can_heartbeat_pack(d, &m, sizeof d));
}

/* Drain what the robot sent and check each frame as the operator would. */
static void check_tx(scenario_t *s)
{
    can_frame_t f;
    while (can_ring_pop(&s->tx, &f)) {
        if ((f.id >> 5) != SCENARIO_NODE_ID) {
            s->tx_foreign++;
            continue;
        }
        switch (f.id & 31u) {
        case SWIPENAV_CAN_STATUS_FRAME_ID: {
            struct swipenav_can_status_t st;
            if (swipenav_can_status_unpack(&st, f.data, f.dlc) == 0) {
                s->tx_status++;
                s->last_status_state = st.state;
            }
            break;
        }
        case SWIPENAV_CAN_POSE_FRAME_ID:
            s->tx_pose++;
            break;
        case SWIPENAV_CAN_VELOCITY_FRAME_ID:
            s->tx_velocity++;
            break;
        case SWIPENAV_CAN_BUS_HEALTH_FRAME_ID:
            s->tx_health++;
            break;
        case SWIPENAV_CAN_NAV_STATUS_FRAME_ID:
            s->tx_nav_status++;
            break;
        case SWIPENAV_CAN_COMMAND_REJECT_FRAME_ID: {
            struct swipenav_can_command_reject_t r;
            if (swipenav_can_command_reject_unpack(&r, f.data, f.dlc) == 0) {
                s->tx_reject++;
                s->last_reject_reason = r.reason;
            }
            break;
        }
        default:
            s->tx_foreign++;
            break;
        }
    }
}

/* One 1 ms step of the port's main loop: frames in, tick, plant. Returns
 * the counter delta of robot_tick() (0 without a counter). */
static uint32_t step(scenario_t *s)
{
    const scenario_io_t *io = s->io;
    if (io->wait_tick != NULL) {
        io->wait_tick(io->ctx);
    }
    can_frame_t f;
    while (can_ring_pop(&s->rx, &f)) {
        robot_on_can_frame(&s->robot, &f);
    }
    uint32_t cost = 0u;
    if (io->counter_now != NULL) {
        const uint32_t t0 = io->counter_now(io->ctx);
        robot_tick(&s->robot);
        cost = io->counter_now(io->ctx) - t0;
    } else {
        robot_tick(&s->robot);
    }
    loopback_plant_step_1ms(&s->plant);
    check_tx(s);
    return cost;
}

static void print(scenario_t *s, const char *line) { s->io->print(s->io->ctx, line); }

static void fail(scenario_t *s, const char *why)
{
    char line[96];
    (void)fmt_format(line, sizeof line, "RESULT FAIL %s", why);
    print(s, line);
}

/* Euclidean distance of two Q16.16 points, Q16.16 (Q32.32 square in uint64). */
static fx_t distance(fx_t ax, fx_t ay, fx_t bx, fx_t by)
{
    const int64_t dx = (int64_t)ax - bx;
    const int64_t dy = (int64_t)ay - by;
    return (fx_t)fx_isqrt64((uint64_t)(dx * dx) + (uint64_t)(dy * dy));
}

static int phase_paper(scenario_t *s)
{
    const obstacle_t box = {true, OBSTACLE_BOX, FX_CONST(2.5), FX_CONST(0.1), FX_CONST(0.25), FX_CONST(0.25)};
    send_heartbeat(s);
    send_weights(s, 1000u, 4000u, true, true);   /* w_o = 1.0, w_g = 40 */
    send_goal(s, 5000, 0);
    send_obstacle(s, 0u, OBSTACLE_BOX, 2500, 100, 250, 250);
    send_weights(s, 500u, 4000u, false, false);  /* no set_ bit: must be rejected */
    send_command(s, CMD_START, MODE_PAPER);

    robot_snapshot_t snap;
    fx_t last_x = 0, last_y = 0, max_abs_y = 0;
    int64_t path = 0;
    fx_t min_clear = FX_CONST(1000.0);
    uint32_t t = 0u;
    for (; t < SCENARIO_PAPER_LIMIT_MS; t++) {
        if (t % 100u == 99u) {
            send_heartbeat(s);
        }
        (void)step(s);
        robot_get_snapshot(&s->robot, &snap);
        if (t % 10u == 9u || snap.state == ROBOT_STATE_GOAL_REACHED) {
            /* Path length of the odometry estimate, sampled at 100 Hz. */
            path += distance(snap.x_m, snap.y_m, last_x, last_y);
            last_x = snap.x_m;
            last_y = snap.y_m;
            fx_unit_vec2_t away;
            const fx_vec2_t p = {snap.x_m, snap.y_m};
            const fx_t clear = obstacle_distance(&box, p, &away);
            min_clear = clear < min_clear ? clear : min_clear;
            const fx_t ay = snap.y_m < 0 ? -snap.y_m : snap.y_m;
            max_abs_y = ay > max_abs_y ? ay : max_abs_y;
        }
        if (s->io->trace != NULL && t % 100u == 99u) {
            s->io->trace(s->io->ctx, &snap);
        }
        if (snap.state == ROBOT_STATE_GOAL_REACHED || snap.state == ROBOT_STATE_FAULT) {
            break;
        }
    }
    static char line[240];
    char bx[13], by[13], bt[13], bp[13], bc[13], bm[13];
    (void)fmt_format(line, sizeof line,
                     "SCENARIO node=%u state=%u t_ms=%u x=%s y=%s theta=%s path_m=%s "
                     "min_clear_m=%s max_abs_y_m=%s",
                     (unsigned)SCENARIO_NODE_ID, (unsigned)snap.state, (unsigned)snap.time_ms,
                     fmt_fx(bx, snap.x_m), fmt_fx(by, snap.y_m), fmt_fx(bt, snap.theta_rad),
                     fmt_fx(bp, (fx_t)path), fmt_fx(bc, min_clear), fmt_fx(bm, max_abs_y));
    print(s, line);
    (void)fmt_format(line, sizeof line,
                     "FRAMES rejects=%u reject_reason=%u status=%u pose=%u velocity=%u "
                     "foreign=%u raw_pose=%d,%d,%d",
                     (unsigned)s->tx_reject, (unsigned)s->last_reject_reason,
                     (unsigned)s->tx_status, (unsigned)s->tx_pose, (unsigned)s->tx_velocity,
                     (unsigned)s->tx_foreign, (int)snap.x_m, (int)snap.y_m, (int)snap.theta_rad);
    print(s, line);

    if (snap.state != ROBOT_STATE_GOAL_REACHED) {
        fail(s, "goal not reached");
        return 1;
    }
    if (distance(snap.x_m, snap.y_m, FX_CONST(5.0), 0) > s->cfg.follower.goal_tolerance_m + FX_CONST(0.01)) {
        fail(s, "stopped outside the goal tolerance");
        return 1;
    }
    if (min_clear <= 0) {
        fail(s, "drove into the obstacle");
        return 1;
    }
    /* At least the straight line (odometry cannot shortcut the goal), at
     * most three times it (a robot that wanders off fails). */
    if (path < FX_CONST(5.0) || path > FX_CONST(15.0)) {
        fail(s, "path length outside 5..15 m");
        return 1;
    }
    if (s->tx_reject != 1u || s->last_reject_reason != REJECT_NOTHING_SELECTED) {
        fail(s, "bad SetWeights not rejected exactly once with nothing_selected");
        return 1;
    }
    if (s->tx_status == 0u || s->tx_pose == 0u || s->tx_foreign != 0u) {
        fail(s, "telemetry missing or sent with a wrong id");
        return 1;
    }
    return 0;
}

static int phase_bench(scenario_t *s)
{
    send_command(s, CMD_RESET, 0u);
    send_heartbeat(s);
    /* Two rows of 16 circles (r = 0.2 m) at y = +-2 m, x = -7.5..7.5 m, a
     * corridor around the robot: every obstacle enters grad P at every step
     * (the planner's full cost), their pushes nearly cancel and the goal at
     * (6, 0) pulls the robot along the corridor. */
    for (uint8_t i = 0u; i < SCENARIO_BENCH_OBSTACLES; i++) {
        const int16_t x_mm = (int16_t)(-7500 + 1000 * (i >> 1));
        const int16_t y_mm = (i & 1u) != 0u ? 2000 : -2000;
        send_obstacle(s, i, OBSTACLE_CIRCLE, x_mm, y_mm, 200u, 0u);
        if ((i & 7u) == 7u) {
            (void)step(s); /* the RX ring holds 32 frames: hand them over in eights */
        }
    }
    send_weights(s, 1000u, 4000u, true, true);
    send_goal(s, 6000, 0);
    send_command(s, CMD_START, MODE_PAPER);
    (void)step(s); /* takes the frames */

    uint32_t overhead = 0u;
    if (s->io->counter_now != NULL) {
        const uint32_t a = s->io->counter_now(s->io->ctx);
        overhead = s->io->counter_now(s->io->ctx) - a;
    }
    const uint32_t div = s->cfg.planner_divider != 0u ? s->cfg.planner_divider : 1u;
    uint32_t phase_max[64] = {0u};
    uint64_t phase_sum[64] = {0u};
    uint32_t phase_n[64] = {0u};
    if (div > 64u) {
        fail(s, "planner divider above 64");
        return 1;
    }
    for (uint32_t t = 0u; t < SCENARIO_BENCH_TICKS; t++) {
        if (t % 100u == 99u) {
            send_heartbeat(s);
        }
        const uint32_t raw = step(s);
        const uint32_t cost = raw > overhead ? raw - overhead : 0u;
        const uint32_t ph = t % div;
        phase_max[ph] = cost > phase_max[ph] ? cost : phase_max[ph];
        phase_sum[ph] += cost;
        phase_n[ph]++;
    }
    robot_snapshot_t snap;
    robot_get_snapshot(&s->robot, &snap);
    if (snap.obstacle_count != SCENARIO_BENCH_OBSTACLES || snap.state != ROBOT_STATE_RUNNING ||
        snap.x_m < FX_CONST(0.05)) {
        char line[96];
        char bx[13];
        (void)fmt_format(line, sizeof line, "bench setup: obstacles %u state %u x %s",
                         (unsigned)snap.obstacle_count, (unsigned)snap.state, fmt_fx(bx, snap.x_m));
        fail(s, line);
        return 1;
    }
    if (s->io->counter_now == NULL) {
        return 0;
    }
    /* The planner runs on one phase of the divider: the phase with the
     * largest worst case. */
    uint32_t planner_phase = 0u;
    for (uint32_t ph = 1u; ph < div; ph++) {
        if (phase_max[ph] > phase_max[planner_phase]) {
            planner_phase = ph;
        }
    }
    scenario_bench_t *b = &s->bench;
    uint64_t vsum = 0u;
    b->velocity_max = 0u;
    b->velocity_ticks = 0u;
    for (uint32_t ph = 0u; ph < div; ph++) {
        if (ph == planner_phase) {
            continue;
        }
        b->velocity_max = phase_max[ph] > b->velocity_max ? phase_max[ph] : b->velocity_max;
        vsum += phase_sum[ph];
        b->velocity_ticks += phase_n[ph];
    }
    b->planner_max = phase_max[planner_phase];
    b->planner_ticks = phase_n[planner_phase];
    b->planner_mean = (uint32_t)(phase_sum[planner_phase] / (phase_n[planner_phase] ? phase_n[planner_phase] : 1u));
    b->velocity_mean = (uint32_t)(vsum / (b->velocity_ticks ? b->velocity_ticks : 1u));
    b->counter_overhead = overhead;
    static char line[240];
    (void)fmt_format(line, sizeof line,
                     "BENCH obstacles=%u ticks=%u divider=%u planner_ticks=%u planner_max=%u "
                     "planner_mean=%u velocity_ticks=%u velocity_max=%u velocity_mean=%u overhead=%u",
                     (unsigned)snap.obstacle_count, (unsigned)SCENARIO_BENCH_TICKS, (unsigned)div,
                     (unsigned)b->planner_ticks, (unsigned)b->planner_max, (unsigned)b->planner_mean,
                     (unsigned)b->velocity_ticks, (unsigned)b->velocity_max,
                     (unsigned)b->velocity_mean, (unsigned)overhead);
    print(s, line);

    /* Where the planner tick goes: the gradient sum over the same 32
     * obstacles (eqs. 8-11) and the path follower (eqs. 12-18) alone. */
    static obstacle_table_t table;
    obstacle_table_clear(&table);
    for (uint8_t i = 0u; i < SCENARIO_BENCH_OBSTACLES; i++) {
        const obstacle_t o = {true, OBSTACLE_CIRCLE, (fx_t)((-15 + 2 * (int32_t)(i >> 1)) * FX_ONE / 2),
                              (i & 1u) != 0u ? 2 * FX_ONE : -2 * FX_ONE, FX_CONST(0.2), 0};
        obstacle_table_set(&table, i, &o);
    }
    const fx_vec2_t pos = {snap.x_m, snap.y_m};
    const fx_vec2_t goal = {6 * FX_ONE, 0};
    fx_unit_vec2_t dir = {FX_UNIT_ONE, 0};
    uint32_t c0 = s->io->counter_now(s->io->ctx);
    const bool have = planner_direction(&table, goal, 40 * FX_ONE, FX_ONE, pos, &dir);
    const uint32_t planner_cost = s->io->counter_now(s->io->ctx) - c0 - overhead;
    follower_output_t out;
    c0 = s->io->counter_now(s->io->ctx);
    follower_step(&s->cfg.follower, FOLLOW_PAPER, have, dir, snap.theta_rad, FX_CONST(5.0), &out);
    const uint32_t follower_cost = s->io->counter_now(s->io->ctx) - c0 - overhead;
    (void)fmt_format(line, sizeof line,
                     "PROFILE planner_direction_32=%u per_obstacle=%u follower_step=%u",
                     (unsigned)planner_cost, (unsigned)(planner_cost / SCENARIO_BENCH_OBSTACLES),
                     (unsigned)follower_cost);
    print(s, line);
    return 0;
}

int scenario_run(scenario_t *s, const scenario_io_t *io)
{
    s->io = io;
    s->tx_foreign = s->tx_status = s->tx_pose = s->tx_velocity = s->tx_health = s->tx_reject = 0u;
    s->tx_nav_status = 0u;
    s->last_reject_reason = 0u;
    s->last_status_state = 0u;
    s->heartbeat_counter = 0u;
    can_ring_init(&s->rx);
    can_ring_init(&s->tx);
    robot_config_default(&s->cfg);
    s->cfg.node_id = SCENARIO_NODE_ID;
    loopback_plant_init(&s->plant, s->cfg.encoder_counts_per_wheel_rev);
    s->hal.ctx = s;
    s->hal.can_send = hal_can_send;
    s->hal.motor_set_voltage = hal_motor;
    s->hal.encoder_read = hal_encoders;
    if (robot_init(&s->robot, &s->cfg, &s->hal) != 0) {
        fail(s, "robot_init rejected the default configuration");
        return 1;
    }
    if (phase_paper(s) != 0 || phase_bench(s) != 0) {
        return 1;
    }
    print(s, "RESULT PASS");
    return 0;
}
