/* SPDX-License-Identifier: MIT */
/*
 * robot_assert_abort.c - the core's assertion hook (robot_assert.h) for the
 * hosted programs (both SIL programs, the port's native scenario): a
 * programming error prints where it happened and aborts, so a test run or a
 * sanitizer build stops at the first one.
 */
#include <stdio.h>
#include <stdlib.h>

#include "robot_assert.h"

void robot_assert_failed(const char *file, int line, const char *expr)
{
    fprintf(stderr, "%s:%d: assertion failed: %s\n", file, line, expr);
    fflush(stderr);
    abort();
}
