/* SPDX-License-Identifier: MIT */
/*
 * conf.c - flat `key = number` reader, see conf.h for the accepted subset.
 */
#include "conf.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static bool is_key_char(char c)
{
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
           c == '_' || c == '-';
}

static bool is_digit(char c)
{
    return c >= '0' && c <= '9';
}

static void set_err(char *err, size_t err_len, const char *name, unsigned line,
                    const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;

static void set_err(char *err, size_t err_len, const char *name, unsigned line,
                    const char *fmt, ...)
{
    va_list ap;
    int n;
    if (err == NULL || err_len == 0) {
        return;
    }
    n = line ? snprintf(err, err_len, "%s:%u: ", name, line) : snprintf(err, err_len, "%s: ", name);
    if (n < 0 || (size_t)n >= err_len) {
        return;
    }
    va_start(ap, fmt);
    vsnprintf(err + n, err_len - (size_t)n, fmt, ap);
    va_end(ap);
}

void conf_error(const conf_t *conf, const conf_entry_t *entry, char *err, size_t err_len,
                const char *fmt, ...)
{
    va_list ap;
    int n;
    if (err == NULL || err_len == 0) {
        return;
    }
    n = entry ? snprintf(err, err_len, "%s:%u: ", conf->name, entry->line)
              : snprintf(err, err_len, "%s: ", conf->name);
    if (n < 0 || (size_t)n >= err_len) {
        return;
    }
    va_start(ap, fmt);
    vsnprintf(err + n, err_len - (size_t)n, fmt, ap);
    va_end(ap);
}

/* Scans a TOML decimal number at p; returns the end or NULL. */
static const char *scan_number(const char *p, bool *is_integer)
{
    const char *q = p;
    *is_integer = true;
    if (*q == '+' || *q == '-') {
        ++q;
    }
    if (*q == '0') {
        ++q;
        if (is_digit(*q)) {
            return NULL; /* leading zero */
        }
    } else if (is_digit(*q)) {
        while (is_digit(*q)) ++q;
    } else {
        return NULL;
    }
    if (*q == '.') {
        ++q;
        if (!is_digit(*q)) {
            return NULL;
        }
        while (is_digit(*q)) ++q;
        *is_integer = false;
    }
    if (*q == 'e' || *q == 'E') {
        ++q;
        if (*q == '+' || *q == '-') ++q;
        if (!is_digit(*q)) {
            return NULL;
        }
        while (is_digit(*q)) ++q;
        *is_integer = false;
    }
    return q;
}

static int parse_line(conf_t *conf, char *line, unsigned lineno, char *err, size_t err_len)
{
    char *p = line;
    char *key_start, *key_end, *num_start;
    const char *num_end;
    char numbuf[64];
    bool is_integer;
    double value;
    size_t key_len, i;
    conf_entry_t *e;

    while (*p == ' ' || *p == '\t') ++p;
    if (*p == '\0' || *p == '#') {
        return 0;
    }
    if (*p == '[') {
        set_err(err, err_len, conf->name, lineno,
                "tables ([...]) are not supported: expected `key = number`");
        return -1;
    }
    key_start = p;
    for (;;) {
        if (!is_key_char(*p)) {
            set_err(err, err_len, conf->name, lineno,
                    "expected `key = number` with a bare key of [A-Za-z0-9_-] parts joined by '.'");
            return -1;
        }
        while (is_key_char(*p)) ++p;
        if (*p != '.') {
            break;
        }
        ++p;
    }
    key_end = p;
    while (*p == ' ' || *p == '\t') ++p;
    if (*p != '=') {
        set_err(err, err_len, conf->name, lineno, "expected '=' after key");
        return -1;
    }
    ++p;
    while (*p == ' ' || *p == '\t') ++p;
    num_start = p;
    num_end = scan_number(p, &is_integer);
    if (num_end == NULL || (*num_end != '\0' && *num_end != ' ' && *num_end != '\t' &&
                            *num_end != '#')) {
        set_err(err, err_len, conf->name, lineno,
                "value must be a decimal number such as 2, -0.5 or 1e-3 (strings, booleans, "
                "arrays, hex, inf, nan and '_' are not supported)");
        return -1;
    }
    p = (char *)num_end;
    while (*p == ' ' || *p == '\t') ++p;
    if (*p != '\0' && *p != '#') {
        set_err(err, err_len, conf->name, lineno, "unexpected text after the value");
        return -1;
    }

    key_len = (size_t)(key_end - key_start);
    if (key_len >= CONF_KEY_MAX) {
        set_err(err, err_len, conf->name, lineno, "key longer than %d characters",
                CONF_KEY_MAX - 1);
        return -1;
    }
    if ((size_t)(num_end - num_start) >= sizeof numbuf) {
        set_err(err, err_len, conf->name, lineno, "number longer than %d characters",
                (int)sizeof numbuf - 1);
        return -1;
    }
    memcpy(numbuf, num_start, (size_t)(num_end - num_start));
    numbuf[num_end - num_start] = '\0';
    errno = 0;
    value = strtod(numbuf, NULL);
    if (!isfinite(value) || (errno == ERANGE && fabs(value) > 1.0)) {
        set_err(err, err_len, conf->name, lineno, "number %s out of range", numbuf);
        return -1;
    }
    if (is_integer && fabs(value) >= 9007199254740992.0) {
        set_err(err, err_len, conf->name, lineno, "integer %s not below 2^53", numbuf);
        return -1;
    }
    for (i = 0; i < conf->count; ++i) {
        if (strlen(conf->entry[i].key) == key_len &&
            memcmp(conf->entry[i].key, key_start, key_len) == 0) {
            set_err(err, err_len, conf->name, lineno, "duplicate key '%s' (first set on line %u)",
                    conf->entry[i].key, conf->entry[i].line);
            return -1;
        }
    }
    if (conf->count >= CONF_MAX_ENTRIES) {
        set_err(err, err_len, conf->name, lineno, "more than %d keys", CONF_MAX_ENTRIES);
        return -1;
    }
    e = &conf->entry[conf->count++];
    memcpy(e->key, key_start, key_len);
    e->key[key_len] = '\0';
    e->value = value;
    e->is_integer = is_integer;
    e->line = lineno;
    return 0;
}

static void conf_reset(conf_t *conf, const char *name)
{
    size_t n = strlen(name);
    if (n >= sizeof conf->name) {
        n = sizeof conf->name - 1;
    }
    memcpy(conf->name, name, n);
    conf->name[n] = '\0';
    conf->count = 0;
}

/* Strips a trailing "\n" or "\r\n" (TOML allows both line ends). */
static void chomp(char *s)
{
    size_t n = strlen(s);
    if (n > 0 && s[n - 1] == '\n') s[--n] = '\0';
    if (n > 0 && s[n - 1] == '\r') s[--n] = '\0';
}

/* One line into buf without its line end, byte by byte: fgets cannot tell a
 * NUL byte from the end of the string (a line starting with one would read
 * as blank). 1: a line; 0: end of file; -1: error set. */
static int read_line(FILE *f, char *buf, size_t cap, const char *name, unsigned lineno,
                     char *err, size_t err_len)
{
    size_t n = 0;
    int c = EOF;
    while ((c = getc(f)) != EOF && c != '\n') {
        if (c == '\0') {
            set_err(err, err_len, name, lineno, "NUL byte at column %u (a TOML file is text)",
                    (unsigned)n + 1u);
            return -1;
        }
        if (n >= cap - 1u) {
            set_err(err, err_len, name, lineno, "line longer than %d characters", CONF_LINE_MAX);
            return -1;
        }
        buf[n++] = (char)c;
    }
    buf[n] = '\0';
    if (c == EOF && ferror(f)) {
        set_err(err, err_len, name, lineno, "read error");
        return -1;
    }
    return (c == EOF && n == 0) ? 0 : 1;
}

int conf_parse_stream(conf_t *conf, const char *name, FILE *f, char *err, size_t err_len)
{
    /* CONF_LINE_MAX characters and a '\r' before the '\n' (as before: "\r\n" files) */
    char line[CONF_LINE_MAX + 2];
    unsigned lineno = 0;
    int rc;
    conf_reset(conf, name);
    while ((rc = read_line(f, line, sizeof line, name, lineno + 1u, err, err_len)) != 0) {
        ++lineno;
        if (rc < 0) {
            return -1;
        }
        chomp(line);
        if (parse_line(conf, line, lineno, err, err_len) != 0) {
            return -1;
        }
    }
    return 0;
}

int conf_parse_file(conf_t *conf, const char *path, char *err, size_t err_len)
{
    FILE *f;
    int rc;
    conf_reset(conf, path);
    f = fopen(path, "r");
    if (f == NULL) {
        set_err(err, err_len, path, 0, "cannot open: %s", strerror(errno));
        return -1;
    }
    rc = conf_parse_stream(conf, path, f, err, err_len);
    fclose(f);
    return rc;
}

int conf_parse_text(conf_t *conf, const char *name, const char *text, char *err,
                    size_t err_len)
{
    char line[CONF_LINE_MAX + 3];
    unsigned lineno = 0;
    conf_reset(conf, name);
    while (*text != '\0') {
        const char *nl = strchr(text, '\n');
        size_t n = nl ? (size_t)(nl - text) : strlen(text);
        ++lineno;
        if (n > CONF_LINE_MAX + 1) {
            set_err(err, err_len, name, lineno, "line longer than %d characters", CONF_LINE_MAX);
            return -1;
        }
        memcpy(line, text, n);
        line[n] = '\0';
        chomp(line);
        if (parse_line(conf, line, lineno, err, err_len) != 0) {
            return -1;
        }
        text += n;
        if (*text == '\n') ++text;
    }
    return 0;
}

const conf_entry_t *conf_get(const conf_t *conf, const char *key)
{
    size_t i;
    for (i = 0; i < conf->count; ++i) {
        if (strcmp(conf->entry[i].key, key) == 0) {
            return &conf->entry[i];
        }
    }
    return NULL;
}
