/* SPDX-License-Identifier: MIT */
/*
 * candump.h - candump -l log lines (can-utils' log format, also written and
 * read by python-can's CanutilsLogWriter / LogReader):
 *
 *   (1700000000.123456) can0 0A1#0102
 *
 * Supported: classic CAN 2.0A data frames: a 3-hex-digit standard id
 * (<= 7FF), '#', 0..8 data bytes as an even number of hex digits. A
 * timestamp has 1..9 fraction digits (kept in nanoseconds) and at most
 * CANDUMP_SECONDS_MAX seconds. Extended (8-digit) ids, error frames, remote
 * frames (#R) and CAN FD frames (##) are rejected as unsupported. Blank lines are skipped. Written lines use six
 * fraction digits and upper-case hex, like candump.
 */
#ifndef SWIPENAV_SIM_CANDUMP_H
#define SWIPENAV_SIM_CANDUMP_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "hal.h"

#define CANDUMP_LINE_MAX 256
/* Largest timestamp seconds: t_ns = seconds * 1e9 + fraction fits int64_t. */
#define CANDUMP_SECONDS_MAX INT64_C(9223372035)
#define CANDUMP_IFNAME_MAX 16

typedef struct {
    int64_t t_ns;                    /* timestamp [ns] as written in the log */
    char ifname[CANDUMP_IFNAME_MAX];
    can_frame_t frame;
} candump_record_t;

/* 1: a record; 0: blank line; -1: error, reason (no file:line) in err. */
int candump_parse_line(const char *line, candump_record_t *out, char *err, size_t err_len);

/* Formats one line (with '\n') into buf; returns its length, or 0 if buf is
 * too small (needs at most CANDUMP_LINE_MAX). t_ns >= 0. */
size_t candump_format(char *buf, size_t buf_len, int64_t t_ns, const char *ifname,
                      const can_frame_t *frame);

/* Sequential reader of a log file that also checks the time order. */
typedef struct {
    FILE *file;
    const char *path;
    unsigned line;
    bool have_last;
    int64_t last_t_ns;
} candump_reader_t;

/* 0, or -1 with err "PATH: reason". */
int candump_reader_open(candump_reader_t *rd, const char *path, char *err, size_t err_len);
/* 1: record; 0: end of file; -1: err = "PATH:LINE: reason" (malformed,
 * unsupported, or earlier than the line before). */
int candump_reader_next(candump_reader_t *rd, candump_record_t *out, char *err, size_t err_len);
void candump_reader_close(candump_reader_t *rd);

#endif
