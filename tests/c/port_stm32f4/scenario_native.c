/* SPDX-License-Identifier: MIT */
/*
 * scenario_native.c - the QEMU image's built-in scenario (scenario.c)
 * compiled natively against the native core: prints the same SCENARIO and
 * RESULT lines, so tests/python/port can check that the Thumb-2 build of the
 * core computes bit for bit what the x86-64 build computes.
 *
 * usage: scenario_native [--trace]   (--trace: t x y theta every 100 ms)
 * Exit status 0 when the scenario's checks pass, 1 when not, 2 on bad usage.
 */
#include <stdio.h>
#include <string.h>

#include "fmt.h"
#include "scenario.h"

static scenario_t scen;

static void print_line(void *ctx, const char *line)
{
    (void)ctx;
    printf("%s\n", line);
}

static void trace(void *ctx, const robot_snapshot_t *snap)
{
    (void)ctx;
    char x[13], y[13], th[13];
    printf("TRACE %u %s %s %s\n", (unsigned)snap->time_ms, fmt_fx(x, snap->x_m),
           fmt_fx(y, snap->y_m), fmt_fx(th, snap->theta_rad));
}

int main(int argc, char **argv)
{
    bool want_trace = false;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--trace") == 0) {
            want_trace = true;
        } else {
            fprintf(stderr, "scenario_native: unknown argument '%s' (expected: --trace)\n", argv[i]);
            return 2;
        }
    }
    const scenario_io_t io = {NULL, NULL, NULL, NULL, print_line, want_trace ? trace : NULL};
    return scenario_run(&scen, &io);
}
