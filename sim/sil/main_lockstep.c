/*
 * main_lockstep.c - swipenav-sil: the lockstep software-in-the-loop run.
 *
 * The real firmware core (robot_t, built natively) drives the simulated
 * plant (sim/plant) in 1 ms steps, as fast as the host allows; the operator's
 * CAN frames come from a candump -l log and every frame the robot sends is
 * logged the same way. See usage() for the files.
 */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "candump.h"
#include "cli_args.h"
#include "conf.h"
#include "plant_file.h"
#include "sil_world.h"
#include "trace_csv.h"

#define PROG "swipenav-sil"
#define EXIT_USAGE SIL_EXIT_USAGE

static const char usage_text[] =
    "usage: " PROG " --plant PLANT.toml --config SCEN.conf --frames IN.log\n"
    "                    --trace OUT.csv --tx-log OUT.log [--trace-every N] [--quiet]\n"
    "\n"
    "Lockstep software-in-the-loop: the real firmware core (robot_tick at 1 kHz)\n"
    "drives the DC-motor + body plant (paper eqs. 1-7, RK4, voltage held over each\n"
    "1 ms tick), as fast as the host allows.\n"
    "\n"
    "  --plant FILE       plant parameters, flat `key = number` lines\n"
    "                     (sim/params/plant.toml)\n"
    "  --config FILE      scenario, same format: duration_s (required), start_x_m,\n"
    "                     start_y_m, start_theta_rad, node_id (0..63), stop_at_goal\n"
    "                     (0/1: end settle_s after the robot reports goal_reached),\n"
    "                     settle_s (default 0.5), log_t0 (seconds subtracted from the\n"
    "                     frame time stamps, default 0), plant.<key> (overrides a\n"
    "                     key of the plant file)\n"
    "  --frames FILE      frames sent to the robot, candump -l lines\n"
    "                     `(SECONDS.FRACTION) IFACE III#HEXDATA` in time order; each\n"
    "                     is delivered at the first 1 ms tick at or after its time\n"
    "                     (minus log_t0). Classic 11-bit data frames only.\n"
    "  --trace FILE       CSV, one row at t = 0 and per tick (or per N ticks, and the\n"
    "                     last): t_s, true pose, odometry estimate, true v, omega,\n"
    "                     wheel rates, plant voltages, active w_o, w_g, robot state\n"
    "  --tx-log FILE      every frame the robot sent, candump -l lines, interface\n"
    "                     can0, time stamp = sim time + log_t0\n"
    "  --trace-every N    write every N-th tick only (default 1)\n"
    "  --quiet            no summary on stdout\n"
    "  --help             this text\n"
    "\n"
    "Exit status: 0 done, 1 run-time failure (writing an output), 2 bad usage or\n"
    "bad input (the message names FILE:LINE and the reason).\n";


/* Big stdio buffers: the run writes a few MB and must stay I/O-light. */
static char trace_buf[1u << 20];
static char txlog_buf[1u << 18];

/* Static: far too big for a small stack, and no heap. */
static conf_t plant_conf;
static conf_t scen_conf;
static sil_world_t world;

typedef struct {
    FILE *file;
    int64_t t0_ns;
    int failed;
} tx_log_t;

static bool on_tx(void *ctx, int64_t t_ns, const can_frame_t *frame)
{
    tx_log_t *log = (tx_log_t *)ctx;
    char line[CANDUMP_LINE_MAX];
    size_t n = candump_format(line, sizeof line, t_ns + log->t0_ns, "can0", frame);
    if (n == 0 || fwrite(line, 1, n, log->file) != n) {
        log->failed = 1;
    }
    return true;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static int usage_error(const char *msg, const char *arg)
{
    return sil_usage_error(PROG, msg, arg);
}

int main(int argc, char **argv)
{
    const char *plant_path = NULL, *config_path = NULL, *frames_path = NULL;
    const char *trace_path = NULL, *txlog_path = NULL;
    unsigned long trace_every = 1;
    int quiet = 0;
    char err[1024];
    plant_params_t params;
    sil_scenario_t sc;
    candump_reader_t rd;
    candump_record_t rec;
    tx_log_t txlog;
    FILE *trace;
    uint64_t n_ticks, end_tick, goal_tick = 0, k;
    uint64_t frames_total = 0, frames_delivered = 0, frames_late = 0;
    int64_t t0_ns, rec_t_ns = 0;
    int have_rec, rc, i, goal_seen = 0;
    double path_m = 0.0, px, py, wall0, wall;

    for (i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const char **slot = NULL;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fputs(usage_text, stdout);
            return 0;
        } else if (strcmp(a, "--quiet") == 0) {
            quiet = 1;
            continue;
        } else if (strcmp(a, "--plant") == 0) {
            slot = &plant_path;
        } else if (strcmp(a, "--config") == 0) {
            slot = &config_path;
        } else if (strcmp(a, "--frames") == 0) {
            slot = &frames_path;
        } else if (strcmp(a, "--trace") == 0) {
            slot = &trace_path;
        } else if (strcmp(a, "--tx-log") == 0) {
            slot = &txlog_path;
        } else if (strcmp(a, "--trace-every") == 0) {
            if (i + 1 >= argc) {
                return usage_error("--trace-every needs a value", NULL);
            }
            if (sil_parse_uint(argv[++i], 1, 1000000, &trace_every) != 0) {
                return usage_error("--trace-every must be an integer 1..1000000, got", argv[i]);
            }
            continue;
        } else {
            return usage_error("unknown option", a);
        }
        if (i + 1 >= argc) {
            return usage_error("option needs a file name:", a);
        }
        if (*slot != NULL) {
            return usage_error("option given twice:", a);
        }
        *slot = argv[++i];
    }
    if (plant_path == NULL) return usage_error("missing --plant FILE", NULL);
    if (config_path == NULL) return usage_error("missing --config FILE", NULL);
    if (frames_path == NULL) return usage_error("missing --frames FILE", NULL);
    if (trace_path == NULL) return usage_error("missing --trace FILE", NULL);
    if (txlog_path == NULL) return usage_error("missing --tx-log FILE", NULL);

    /* ---- inputs: all checked before anything is written */
    if (plant_file_load(&plant_conf, plant_path, &params, err, sizeof err) != 0 ||
        conf_parse_file(&scen_conf, config_path, err, sizeof err) != 0 ||
        sil_scenario_load(&scen_conf, &params, &sc, err, sizeof err) != 0) {
        fprintf(stderr, PROG ": %s\n", err);
        return EXIT_USAGE;
    }
    t0_ns = sc.log_t0_us * 1000;
    /* First pass over the frames: syntax, order, not before log_t0. */
    if (candump_reader_open(&rd, frames_path, err, sizeof err) != 0) {
        fprintf(stderr, PROG ": %s\n", err);
        return EXIT_USAGE;
    }
    while ((rc = candump_reader_next(&rd, &rec, err, sizeof err)) == 1) {
        if (rec.t_ns < t0_ns) {
            fprintf(stderr, PROG ": %s:%u: frame time stamp is before log_t0 (%.6f s)\n",
                    frames_path, rd.line, (double)sc.log_t0_us * 1e-6);
            candump_reader_close(&rd);
            return EXIT_USAGE;
        }
        frames_total++;
    }
    if (rc < 0) {
        fprintf(stderr, PROG ": %s\n", err);
        candump_reader_close(&rd);
        return EXIT_USAGE;
    }
    rewind(rd.file);
    rd.line = 0;
    rd.have_last = false;

    if (sil_world_init(&world, &params, sc.start_x_m, sc.start_y_m, sc.start_theta_rad, sc.node_id,
                       err, sizeof err) != 0) {
        fprintf(stderr, PROG ": %s: %s\n", config_path, err);
        candump_reader_close(&rd);
        return EXIT_USAGE;
    }

    /* ---- outputs */
    trace = fopen(trace_path, "w");
    if (trace == NULL) {
        fprintf(stderr, PROG ": cannot write --trace '%s': %s\n", trace_path, strerror(errno));
        candump_reader_close(&rd);
        return EXIT_USAGE;
    }
    txlog.file = fopen(txlog_path, "w");
    if (txlog.file == NULL) {
        fprintf(stderr, PROG ": cannot write --tx-log '%s': %s\n", txlog_path, strerror(errno));
        fclose(trace);
        candump_reader_close(&rd);
        return EXIT_USAGE;
    }
    setvbuf(trace, trace_buf, _IOFBF, sizeof trace_buf);
    setvbuf(txlog.file, txlog_buf, _IOFBF, sizeof txlog_buf);
    txlog.t0_ns = t0_ns;
    txlog.failed = 0;
    sil_world_set_tx(&world, on_tx, &txlog);

    /* ---- run */
    n_ticks = (uint64_t)floor(sc.duration_s * 1000.0 + 0.5);
    end_tick = n_ticks;
    sil_trace_write_header(trace);
    rc = sil_trace_write_row(trace, &world);
    px = world.plant.state.x_m;
    py = world.plant.state.y_m;
    have_rec = candump_reader_next(&rd, &rec, err, sizeof err);
    if (have_rec == 1) rec_t_ns = rec.t_ns - t0_ns;
    wall0 = now_s();
    for (k = 1; k <= end_tick && rc == 0; ++k) {
        const int64_t t_ns = (int64_t)k * 1000000;
        robot_state_t st;
        sil_world_integrate_1ms(&world);
        /* frames due at this tick: time <= t (the first tick at or after) */
        while (have_rec == 1 && rec_t_ns <= t_ns) {
            sil_world_rx(&world, &rec.frame);
            frames_delivered++;
            have_rec = candump_reader_next(&rd, &rec, err, sizeof err);
            if (have_rec == 1) rec_t_ns = rec.t_ns - t0_ns;
        }
        if (have_rec < 0) { /* cannot happen after the first pass, but an edited file could */
            fprintf(stderr, PROG ": %s\n", err);
            rc = -2;
            break;
        }
        sil_world_tick(&world);
        path_m += hypot(world.plant.state.x_m - px, world.plant.state.y_m - py);
        px = world.plant.state.x_m;
        py = world.plant.state.y_m;
        st = sil_world_robot_state(&world);
        if (!goal_seen && st == ROBOT_STATE_GOAL_REACHED) {
            goal_seen = 1;
            goal_tick = k;
            if (sc.stop_at_goal) {
                uint64_t settle = (uint64_t)floor(sc.settle_s * 1000.0 + 0.5);
                if (k + settle < end_tick) end_tick = k + settle;
            }
        }
        if (k % trace_every == 0u || k == end_tick) {
            rc = sil_trace_write_row(trace, &world);
        }
    }
    wall = now_s() - wall0;
    frames_late = frames_total - frames_delivered;
    candump_reader_close(&rd);

    if (fflush(trace) != 0 || ferror(trace) || rc == -1) {
        fprintf(stderr, PROG ": writing --trace '%s' failed: %s\n", trace_path, strerror(errno));
        fclose(trace);
        fclose(txlog.file);
        return 1;
    }
    fclose(trace);
    if (fflush(txlog.file) != 0 || ferror(txlog.file) || txlog.failed) {
        fprintf(stderr, PROG ": writing --tx-log '%s' failed\n", txlog_path);
        fclose(txlog.file);
        return 1;
    }
    fclose(txlog.file);
    if (rc == -2) {
        return EXIT_USAGE;
    }

    if (!quiet) {
        sil_trace_row_t r;
        const uint64_t ran = end_tick < n_ticks ? end_tick : n_ticks;
        sil_world_trace(&world, &r);
        printf(PROG ": %.3f s simulated in %.1f ms (%.0fx real time, trace and log included)\n",
               (double)ran * 1e-3, wall * 1e3, wall > 0.0 ? (double)ran * 1e-3 / wall : 0.0);
        printf("  state %s", sil_state_name(r.state));
        if (goal_seen) {
            printf(" (goal_reached at %.3f s)", (double)goal_tick * 1e-3);
        }
        printf("\n  true pose (%.4f, %.4f, %.4f)  estimate (%.4f, %.4f, %.4f)  path %.4f m\n",
               r.x_true_m, r.y_true_m, r.theta_true_rad, r.x_est_m, r.y_est_m, r.theta_est_rad,
               path_m);
        printf("  frames: %llu delivered, %llu after the end of the run; robot sent %llu\n",
               (unsigned long long)frames_delivered, (unsigned long long)frames_late,
               (unsigned long long)world.tx_frames);
    }
    return 0;
}
