/* SPDX-License-Identifier: MIT */
/*
 * trace_csv.h - the SIL trace: CSV with the header sil_trace_header, one row
 * per traced tick (true pose from the plant, estimate and set points from the
 * robot snapshot, active weights, state).
 */
#ifndef SWIPENAV_SIL_TRACE_CSV_H
#define SWIPENAV_SIL_TRACE_CSV_H

#include <stdio.h>

#include "sil_world.h"

extern const char sil_trace_header[];

/* 0, or -1 when the write failed. */
int sil_trace_write_header(FILE *f);
int sil_trace_write_row(FILE *f, const sil_world_t *w);

/* The robot state (the trace's state column) as a word, for summaries. */
const char *sil_state_name(int state);

#endif
