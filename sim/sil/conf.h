/* SPDX-License-Identifier: MIT */
/*
 * conf.h - reader of the flat `key = number` files of the SIL: the plant file
 * (sim/params/plant.toml) and the scenario files (*.conf).
 *
 * Accepted lines (a strict subset of TOML, so Python's tomllib reads the same
 * files with the same meaning):
 *
 *   # comment
 *   key = number          # trailing comment
 *   (blank)
 *
 * key: bare TOML key parts [A-Za-z0-9_-]+ joined by '.' (e.g. plant.mass_kg).
 * number: TOML decimal integer or float: [+-]?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?
 * (no underscores, hex, inf or nan). Anything else, a duplicate key, a line
 * over CONF_LINE_MAX characters or more than CONF_MAX_ENTRIES keys is an
 * error "FILE:LINE: reason".
 *
 * Statically sized: no heap.
 */
#ifndef SWIPENAV_SIM_CONF_H
#define SWIPENAV_SIM_CONF_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

#define CONF_MAX_ENTRIES 96
#define CONF_KEY_MAX 64
#define CONF_LINE_MAX 510
#define CONF_NAME_MAX 256

typedef struct {
    char key[CONF_KEY_MAX];
    double value;
    bool is_integer;   /* written as an integer literal (no '.', no exponent) */
    unsigned line;
} conf_entry_t;

typedef struct {
    char name[CONF_NAME_MAX];    /* file name, for messages */
    conf_entry_t entry[CONF_MAX_ENTRIES];
    size_t count;
} conf_t;

/* 0, or -1 with err = "FILE:LINE: reason" (or "FILE: reason"). */
int conf_parse_file(conf_t *conf, const char *path, char *err, size_t err_len);
/* Same, from an open stream (not closed); name is used in messages. A NUL
 * byte in a line is an error. */
int conf_parse_stream(conf_t *conf, const char *name, FILE *f, char *err, size_t err_len);
/* Same, from a NUL-terminated text; name is used in messages. */
int conf_parse_text(conf_t *conf, const char *name, const char *text, char *err,
                    size_t err_len);

/* NULL when the key is absent. */
const conf_entry_t *conf_get(const conf_t *conf, const char *key);

/* Formats "NAME:LINE: " + message into err (for the callers' semantic checks). */
void conf_error(const conf_t *conf, const conf_entry_t *entry, char *err, size_t err_len,
                const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;

#endif
