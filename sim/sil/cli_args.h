/* SPDX-License-Identifier: MIT */
/*
 * cli_args.h - command-line helpers shared by the SIL programs
 * (swipenav-sil, swipenav-sil-can): the one form of a usage error, and
 * strict number parsing (the whole argument, within [lo, hi]).
 */
#ifndef SWIPENAV_SIM_CLI_ARGS_H
#define SWIPENAV_SIM_CLI_ARGS_H

/* Exit status of bad usage or bad input, for both programs. */
#define SIL_EXIT_USAGE 2

/* Prints "PROG: msg 'arg' (see --help)" (without the quoted part when arg
 * is NULL) on stderr; returns SIL_EXIT_USAGE. */
int sil_usage_error(const char *prog, const char *msg, const char *arg);

/* 0 and *out set when s is a whole finite decimal number in [lo, hi]; -1
 * otherwise (*out untouched). */
int sil_parse_double(const char *s, double lo, double hi, double *out);

/* The same for an unsigned decimal integer: digits only, no sign, no
 * spaces. */
int sil_parse_uint(const char *s, unsigned long lo, unsigned long hi, unsigned long *out);

#endif
