/* SPDX-License-Identifier: MIT */
/*
 * robot_assert_cmocka.c - the core's assertion hook (robot_assert.h) in the
 * cmocka tests: hands the failure to cmocka's mock_assert, so a test can
 * expect it with expect_assert_failure() and any other test fails on it.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <cmocka.h>

#include "robot_assert.h"

void robot_assert_failed(const char *file, int line, const char *expr)
{
    mock_assert(0, expr, file, line);
    abort(); /* mock_assert returns only when no test expects it: unreachable */
}
