/*
 * scenario.h - the built-in scenario of the QEMU build (and of its native
 * twin in tests/c/port_stm32f4): the core on the loop-back plant, driven only
 * through CAN frames packed with the generated codec, exactly as the operator
 * would drive it.
 *
 * Phase "paper" (NOTES.md section 3): goal (5, 0), a 0.5 m box at
 * (2.5, 0.1), w_g = 40, w_o = 1, paper follow mode, heartbeats every 100 ms,
 * one deliberately bad SetWeights (no set_ bit) that must be rejected; runs
 * until the goal is reached (or 40 s). Checks: goal reached within the
 * tolerance, never inside the box, path 5..15 m, exactly one reject with
 * reason nothing_selected, telemetry present with this node's ids. Phase "bench": 32 obstacles in two
 * rows along the path, 1000 ticks timed with the caller's counter, sorted
 * into planner ticks and velocity-loop-only ticks.
 *
 * Output, one line each (integers and 4-decimal fixed point, no float):
 *   SCENARIO node=.. state=.. t_ms=.. x=.. y=.. path_m=.. min_clear_m=.. ...
 *   FRAMES rejects=.. status=.. pose=.. ... raw_pose=x,y,theta (Q16.16)
 *   BENCH obstacles=32 ... planner_max=.. velocity_max=..   (with a counter)
 *   PROFILE planner_direction_32=.. per_obstacle=.. follower_step=..
 *   RESULT PASS | RESULT FAIL <reason>
 */
#ifndef SWIPENAV_SCENARIO_H
#define SWIPENAV_SCENARIO_H

#include <stdbool.h>
#include <stdint.h>

#include "can_ring.h"
#include "loopback_plant.h"
#include "robot.h"

#define SCENARIO_NODE_ID 3u          /* not 0: the id layout (node << 5) is exercised */
#define SCENARIO_PAPER_LIMIT_MS 40000u
#define SCENARIO_BENCH_TICKS 1000u
#define SCENARIO_BENCH_OBSTACLES 32u

typedef struct {
    void *ctx;
    /* Wait for the next 1 ms tick (the image's SysTick); NULL: free-running. */
    void (*wait_tick)(void *ctx);
    /* Free-running counter for the tick cost (QEMU: instructions); NULL: none. */
    uint32_t (*counter_now)(void *ctx);
    /* Also drive the real outputs (the image's PWM registers); may be NULL. */
    void (*motor_hook)(void *ctx, fx_t right_v, fx_t left_v);
    /* Print one line (without newline). */
    void (*print)(void *ctx, const char *line);
    /* Every 100 ms of the paper phase (native trace for plots); may be NULL. */
    void (*trace)(void *ctx, const robot_snapshot_t *snap);
} scenario_io_t;

typedef struct {
    uint32_t planner_max, planner_mean, planner_ticks;
    uint32_t velocity_max, velocity_mean, velocity_ticks;
    uint32_t counter_overhead;
} scenario_bench_t;

typedef struct {
    robot_t robot;
    robot_config_t cfg;
    robot_hal_t hal;
    loopback_plant_t plant;
    can_ring_t rx;    /* frames to the robot: scenario -> ring -> robot_on_can_frame */
    can_ring_t tx;    /* frames from the robot: can_send -> ring -> checked here */
    const scenario_io_t *io;
    uint32_t tx_foreign, tx_status, tx_pose, tx_velocity, tx_health, tx_reject, tx_nav_status;
    uint8_t last_reject_reason, last_status_state;
    uint8_t heartbeat_counter;
    scenario_bench_t bench;
} scenario_t;

/* Runs both phases; returns 0 when every check passed, 1 otherwise. */
int scenario_run(scenario_t *s, const scenario_io_t *io);

#endif
