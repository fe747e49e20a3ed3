/* SPDX-License-Identifier: MIT */
/*
 * cli_args.c - see cli_args.h.
 */
#include "cli_args.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

int sil_usage_error(const char *prog, const char *msg, const char *arg)
{
    if (arg != NULL) {
        fprintf(stderr, "%s: %s '%s' (see --help)\n", prog, msg, arg);
    } else {
        fprintf(stderr, "%s: %s (see --help)\n", prog, msg);
    }
    return SIL_EXIT_USAGE;
}

int sil_parse_double(const char *s, double lo, double hi, double *out)
{
    char *end;
    double v;
    if (s == NULL || *s == '\0') return -1;
    errno = 0;
    v = strtod(s, &end);
    if (*end != '\0' || errno != 0 || !isfinite(v) || v < lo || v > hi) return -1;
    *out = v;
    return 0;
}

int sil_parse_uint(const char *s, unsigned long lo, unsigned long hi, unsigned long *out)
{
    char *end;
    unsigned long v;
    if (s == NULL || *s < '0' || *s > '9') return -1;
    errno = 0;
    v = strtoul(s, &end, 10);
    if (*end != '\0' || errno != 0 || v < lo || v > hi) return -1;
    *out = v;
    return 0;
}
