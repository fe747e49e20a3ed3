/* SPDX-License-Identifier: MIT */
/*
 * tick_bench.c - swipenav-tick-bench: cost of one robot_tick() of the real
 * firmware core, built natively, with 32 obstacles, a goal and the robot
 * running.
 *
 *   --kind planner   planner_divider = 1: every tick runs the planner
 *                    (eqs. 8-11 over 32 obstacles) and the follower (12-18)
 *                    besides the wheel PI loops and odometry: the cost of the
 *                    100 Hz "planner tick" of the real configuration.
 *   --kind velocity  planner_divider = 65535: no planner step among the
 *                    measured ticks (at most one, in 65535): the cost of the
 *                    other nine ticks out of ten (PI loops, odometry,
 *                    telemetry when due). The wheel set points stay 0 here
 *                    (no planner step has run); the PI and odometry code
 *                    paths do not depend on the speed.
 *
 * The measured function is tick_bench_measured_tick() (robot_tick only):
 * callgrind's --toggle-collect counts its instructions (sim/sil.mk,
 * bench-tick-instructions); the program also prints the wall-clock time per
 * tick. The robot moves through a plant (sim/plant) that is stepped outside
 * the measured function; the HAL is trivial (cached encoder counts, stored
 * voltages, a counting can_send), so the count is the core's own work.
 * Telemetry frames (Status, Pose, Velocity, BusHealth) are built as in the
 * firmware and are included, amortised over the ticks.
 */
#define _POSIX_C_SOURCE 200809L

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "conf.h"
#include "plant.h"
#include "plant_file.h"
#include "robot.h"
#include "sil_frames.h"

#define PROG "swipenav-tick-bench"

typedef struct {
    uint32_t enc_r, enc_l;   /* counts handed to the core at its next read */
    fx_t volts_r, volts_l;   /* last command */
    uint32_t sent, rejects;
} bench_hal_t;

static bool bench_can_send(void *ctx, const can_frame_t *frame)
{
    bench_hal_t *h = (bench_hal_t *)ctx;
    h->sent++;
    if (SIL_FRAME_COMMAND_ID(frame->id) == 19u) { /* CommandReject */
        h->rejects++;
    }
    return true;
}

static void bench_motor(void *ctx, fx_t r, fx_t l)
{
    bench_hal_t *h = (bench_hal_t *)ctx;
    h->volts_r = r;
    h->volts_l = l;
}

static void bench_encoder(void *ctx, uint32_t *r, uint32_t *l)
{
    const bench_hal_t *h = (const bench_hal_t *)ctx;
    *r = h->enc_r;
    *l = h->enc_l;
}

/* The measured region (callgrind --toggle-collect=tick_bench_measured_tick). */
void tick_bench_measured_tick(robot_t *robot) __attribute__((noinline));
void tick_bench_measured_tick(robot_t *robot)
{
    robot_tick(robot);
}

static robot_t robot;
static bench_hal_t bh;
static plant_t plant;
static conf_t plant_conf;

static void plant_to_hal(void)
{
    plant_set_voltage(&plant, (double)bh.volts_r / 65536.0, (double)bh.volts_l / 65536.0);
    plant_step_1ms(&plant);
    plant_encoder_counts(&plant, &bh.enc_r, &bh.enc_l);
}

static int usage(const char *msg, const char *arg)
{
    fprintf(stderr, PROG ": %s%s%s (see --help)\n", msg, arg ? " " : "", arg ? arg : "");
    return 2;
}

int main(int argc, char **argv)
{
    const char *kind = NULL;
    const char *plant_path = "sim/params/plant.toml";
    unsigned long ticks = 20000;
    int quiet = 0, i;
    robot_config_t cfg;
    robot_hal_t hal;
    robot_snapshot_t snap;
    plant_params_t params;
    can_frame_t f;
    char err[600];
    struct timespec t0, t1;
    double ns;

    for (i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "--help") == 0) {
            printf("usage: " PROG " --kind planner|velocity [--ticks N] [--plant FILE] [--quiet]\n\n"
                   "Runs N robot_tick() calls of the firmware core with 32 obstacles, a goal\n"
                   "and the robot running, and prints the wall-clock time per tick.\n"
                   "  --kind planner    every tick is a planner tick (planner_divider 1)\n"
                   "  --kind velocity   no planner step (planner_divider 65535)\n"
                   "  --ticks N         measured ticks, 1..1000000 (default 20000)\n"
                   "  --plant FILE      plant that moves the robot (default sim/params/plant.toml)\n"
                   "  --quiet           print nothing on success\n"
                   "Under valgrind --tool=callgrind --toggle-collect=tick_bench_measured_tick\n"
                   "the instruction total / N is the native cost of one tick.\n");
            return 0;
        } else if (strcmp(argv[i], "--quiet") == 0) {
            quiet = 1;
        } else if (strcmp(argv[i], "--kind") == 0 && i + 1 < argc) {
            kind = argv[++i];
        } else if (strcmp(argv[i], "--plant") == 0 && i + 1 < argc) {
            plant_path = argv[++i];
        } else if (strcmp(argv[i], "--ticks") == 0 && i + 1 < argc) {
            char *end;
            ticks = strtoul(argv[++i], &end, 10);
            if (*end != '\0' || argv[i][0] == '-' || ticks < 1u || ticks > 1000000u) {
                return usage("--ticks must be an integer 1..1000000, got", argv[i]);
            }
        } else {
            return usage("unknown option or missing value:", argv[i]);
        }
    }
    if (kind == NULL || (strcmp(kind, "planner") != 0 && strcmp(kind, "velocity") != 0)) {
        return usage("--kind must be planner or velocity", NULL);
    }
    if (plant_file_load(&plant_conf, plant_path, &params, err, sizeof err) != 0) {
        fprintf(stderr, PROG ": %s\n", err);
        return 2;
    }
    /* start inside the corridor of obstacles (below), heading to the goal */
    if (plant_init(&plant, &params, 6.0, 0.0, 0.0) != 0) {
        fprintf(stderr, PROG ": bad plant parameters\n");
        return 2;
    }

    robot_config_default(&cfg);
    cfg.planner_divider = strcmp(kind, "planner") == 0 ? 1u : 65535u;
    memset(&hal, 0, sizeof hal);
    hal.ctx = &bh;
    hal.can_send = bench_can_send;
    hal.motor_set_voltage = bench_motor;
    hal.encoder_read = bench_encoder;
    if (robot_init(&robot, &cfg, &hal) != 0) {
        fprintf(stderr, PROG ": robot_init rejected planner_divider %u\n", (unsigned)cfg.planner_divider);
        return 1;
    }
    robot_set_pose(&robot, 6 * FX_ONE, 0, 0);

    /* 32 obstacles lining a corridor along the x axis from x = 1 to 12.25 m
     * (circles and boxes alternating, both sides), the robot inside it at
     * x = 6 m, the goal beyond its far end with w_g = 200 so that the robot
     * drives the centre line toward it; every planner step sums all 32 terms
     * of eq. (9). */
    for (i = 0; i < 32; ++i) {
        int j = i / 2;
        double x = 1.0 + 0.75 * j;
        double y = (i % 2 ? -1.0 : 1.0) * (1.0 + 0.1 * (j % 3));
        int rc = (j % 2) ? sil_frame_obstacle_set(cfg.node_id, (uint8_t)i, 1, x, y, 0.2, 0.1, &f)
                         : sil_frame_obstacle_set(cfg.node_id, (uint8_t)i, 0, x, y, 0.15, 0.0, &f);
        if (rc != 0) {
            fprintf(stderr, PROG ": cannot encode obstacle %d\n", i);
            return 1;
        }
        robot_on_can_frame(&robot, &f);
    }
    if (sil_frame_set_weights(cfg.node_id, 0, 0.0, 1, 200.0, &f) != 0) return 1;
    robot_on_can_frame(&robot, &f);
    if (sil_frame_set_goal(cfg.node_id, 25.0, 0.0, &f) != 0) return 1;
    robot_on_can_frame(&robot, &f);
    if (sil_frame_command(cfg.node_id, 1, 1, &f) != 0) return 1; /* start, paper mode */
    robot_on_can_frame(&robot, &f);

    /* warm-up (not measured): leave the start transient */
    for (i = 0; i < 200; ++i) {
        plant_to_hal();
        robot_tick(&robot);
    }
    robot_get_snapshot(&robot, &snap);
    if (bh.rejects != 0u || snap.obstacle_count != 32u || snap.state != ROBOT_STATE_RUNNING) {
        fprintf(stderr, PROG ": set-up failed: %u rejected frames, %u obstacles, state %d\n",
                (unsigned)bh.rejects, (unsigned)snap.obstacle_count, (int)snap.state);
        return 1;
    }

    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (i = 0; i < (int)ticks; ++i) {
        plant_to_hal();
        tick_bench_measured_tick(&robot);
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    ns = ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec)) / (double)ticks;

    robot_get_snapshot(&robot, &snap);
    if (snap.state != ROBOT_STATE_RUNNING || snap.obstacle_count != 32u || bh.rejects != 0u) {
        fprintf(stderr, PROG ": robot left RUNNING (state %d) during the measurement: "
                        "the numbers would not be of running ticks\n", (int)snap.state);
        return 1;
    }
    /* planner ticks must have driven it forward through the corridor (the
     * velocity kind never plans: its wheel set points stay 0) */
    if (cfg.planner_divider == 1u &&
        (snap.x_m < 7 * FX_ONE || snap.y_m > FX_ONE / 2 || snap.y_m < -FX_ONE / 2)) {
        fprintf(stderr, PROG ": robot did not drive along the corridor (at %.2f, %.2f)\n",
                (double)snap.x_m / 65536.0, (double)snap.y_m / 65536.0);
        return 1;
    }
    if (!quiet) {
        printf(PROG ": kind %s, %lu ticks, 32 obstacles: %.1f ns per tick (wall clock, plant "
               "stepping included); robot at (%.2f, %.2f), %u frames sent\n",
               kind, ticks, ns, (double)snap.x_m / 65536.0, (double)snap.y_m / 65536.0,
               (unsigned)bh.sent);
    }
    return 0;
}
