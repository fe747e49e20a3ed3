/* SPDX-License-Identifier: MIT */
/*
 * candump.c - candump -l log lines, see candump.h.
 */
#include "candump.h"

#include <errno.h>
#include <string.h>

static int hex_value(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

static bool is_space(char c)
{
    return c == ' ' || c == '\t';
}

int candump_parse_line(const char *line, candump_record_t *out, char *err, size_t err_len)
{
    const char *p = line;
    const char *q;
    int64_t sec = 0, frac_ns = 0;
    int ndig = 0, nfrac = 0;
    size_t n;
    unsigned id = 0;
    int nid = 0;

    while (is_space(*p)) ++p;
    /* blank: nothing but the line end (a '\r' followed by text once read as
     * blank too, found by tests/fuzz) */
    q = p;
    if (*q == '\r') ++q;
    if (*q == '\n') ++q;
    if (*q == '\0') {
        return 0;
    }
    memset(out, 0, sizeof *out);

    /* (seconds.fraction) */
    if (*p != '(') {
        snprintf(err, err_len, "expected '(' starting a timestamp like (0.001000) can0 0A1#0102");
        return -1;
    }
    ++p;
    while (*p >= '0' && *p <= '9') {
        if (++ndig > 12) {
            snprintf(err, err_len, "timestamp seconds longer than 12 digits");
            return -1;
        }
        sec = sec * 10 + (*p - '0');
        ++p;
    }
    if (ndig == 0 || *p != '.') {
        snprintf(err, err_len, "timestamp must be (SECONDS.FRACTION), e.g. (0.001000)");
        return -1;
    }
    ++p;
    while (*p >= '0' && *p <= '9') {
        if (++nfrac > 9) {
            snprintf(err, err_len, "timestamp has more than 9 fraction digits");
            return -1;
        }
        frac_ns = frac_ns * 10 + (*p - '0');
        ++p;
    }
    if (nfrac == 0 || *p != ')') {
        snprintf(err, err_len, "timestamp must be (SECONDS.FRACTION), e.g. (0.001000)");
        return -1;
    }
    ++p;
    /* the time in nanoseconds must fit int64_t (found by tests/fuzz) */
    if (sec > CANDUMP_SECONDS_MAX) {
        snprintf(err, err_len, "timestamp seconds above %lld (nanoseconds must fit 64 bits)",
                 (long long)CANDUMP_SECONDS_MAX);
        return -1;
    }
    for (; nfrac < 9; ++nfrac) frac_ns *= 10;
    out->t_ns = sec * 1000000000 + frac_ns;

    /* interface */
    if (!is_space(*p)) {
        snprintf(err, err_len, "expected a space and an interface name after the timestamp");
        return -1;
    }
    while (is_space(*p)) ++p;
    q = p;
    while (*q != '\0' && !is_space(*q) && *q != '\n' && *q != '\r') ++q;
    n = (size_t)(q - p);
    if (n == 0 || n >= CANDUMP_IFNAME_MAX) {
        snprintf(err, err_len, "interface name must be 1..%d characters", CANDUMP_IFNAME_MAX - 1);
        return -1;
    }
    memcpy(out->ifname, p, n);
    out->ifname[n] = '\0';
    p = q;
    if (!is_space(*p)) {
        snprintf(err, err_len, "expected a frame ID#DATA after the interface name");
        return -1;
    }
    while (is_space(*p)) ++p;

    /* ID */
    while (hex_value(*p) >= 0) {
        if (nid < 9) id = (id << 4) | (unsigned)hex_value(*p);
        ++nid;
        ++p;
    }
    if (*p != '#') {
        snprintf(err, err_len, "frame must be ID#DATA with a hexadecimal ID, e.g. 0A1#0102");
        return -1;
    }
    if (nid == 8) {
        snprintf(err, err_len, "extended (29-bit) and error frames are not supported: "
                               "only 3-digit standard ids");
        return -1;
    }
    if (nid != 3) {
        snprintf(err, err_len, "CAN id must have 3 hex digits (standard 11-bit id), got %d", nid);
        return -1;
    }
    if (id > 0x7FFu) {
        snprintf(err, err_len, "standard CAN id %03X exceeds 7FF", id);
        return -1;
    }
    out->frame.id = (uint16_t)id;
    ++p; /* '#' */
    if (*p == '#') {
        snprintf(err, err_len, "CAN FD frames (ID##FLAGS...) are not supported");
        return -1;
    }
    if (*p == 'R' || *p == 'r') {
        snprintf(err, err_len, "remote frames (ID#R) are not supported");
        return -1;
    }
    /* DATA */
    n = 0;
    while (hex_value(p[0]) >= 0) {
        if (hex_value(p[1]) < 0) {
            snprintf(err, err_len, "data must be an even number of hex digits");
            return -1;
        }
        if (n >= 8) {
            snprintf(err, err_len, "more than 8 data bytes (classic CAN only)");
            return -1;
        }
        out->frame.data[n++] = (uint8_t)((hex_value(p[0]) << 4) | hex_value(p[1]));
        p += 2;
    }
    out->frame.dlc = (uint8_t)n;
    if (*p == '.') {
        snprintf(err, err_len, "'.'-separated data bytes are not candump -l format");
        return -1;
    }
    while (is_space(*p)) ++p;
    if (*p == '\r') ++p;
    if (*p == '\n') ++p;
    if (*p != '\0') {
        snprintf(err, err_len, "unexpected text after the frame data");
        return -1;
    }
    return 1;
}

size_t candump_format(char *buf, size_t buf_len, int64_t t_ns, const char *ifname,
                      const can_frame_t *frame)
{
    static const char hex[] = "0123456789ABCDEF";
    char tmp[CANDUMP_LINE_MAX];
    char digits[24];
    int64_t us = t_ns / 1000;
    int64_t sec = us / 1000000;
    int64_t frac = us % 1000000;
    size_t n = 0, nd = 0, ifl = strlen(ifname);
    int i;
    if (t_ns < 0 || ifl >= CANDUMP_IFNAME_MAX || frame->dlc > 8u) {
        return 0;
    }
    /* Hand-written formatting: the SIL writes one line per sent frame and
     * must run far faster than real time. "(%010lld.%06lld) %s %03X#..." */
    tmp[n++] = '(';
    do {
        digits[nd++] = (char)('0' + (int)(sec % 10));
        sec /= 10;
    } while (sec > 0);
    while (nd < 10) digits[nd++] = '0';
    while (nd > 0) tmp[n++] = digits[--nd];
    tmp[n++] = '.';
    for (i = 5; i >= 0; --i) {
        tmp[n + (size_t)i] = (char)('0' + (int)(frac % 10));
        frac /= 10;
    }
    n += 6;
    tmp[n++] = ')';
    tmp[n++] = ' ';
    memcpy(tmp + n, ifname, ifl);
    n += ifl;
    tmp[n++] = ' ';
    tmp[n++] = hex[(frame->id >> 8) & 0x7u];
    tmp[n++] = hex[(frame->id >> 4) & 0xFu];
    tmp[n++] = hex[frame->id & 0xFu];
    tmp[n++] = '#';
    for (i = 0; i < (int)frame->dlc; ++i) {
        tmp[n++] = hex[frame->data[i] >> 4];
        tmp[n++] = hex[frame->data[i] & 0xFu];
    }
    tmp[n++] = '\n';
    if (n + 1 > buf_len) {
        return 0;
    }
    memcpy(buf, tmp, n);
    buf[n] = '\0';
    return n;
}

int candump_reader_open(candump_reader_t *rd, const char *path, char *err, size_t err_len)
{
    memset(rd, 0, sizeof *rd);
    rd->path = path;
    rd->file = fopen(path, "r");
    if (rd->file == NULL) {
        snprintf(err, err_len, "%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    return 0;
}

/* Reads one line (its '\n' kept) into buf, byte by byte: fgets cannot tell
 * a NUL byte from the end of the string, so a line starting with one would
 * read as blank. 1: a line; 0: end of file; -1: error in why. */
static int read_line(FILE *f, char *buf, size_t cap, char *why, size_t why_len)
{
    size_t n = 0;
    int c = EOF;
    while ((c = getc(f)) != EOF) {
        if (c == '\0') {
            snprintf(why, why_len, "NUL byte at column %u (a candump log is text)", (unsigned)n + 1u);
            return -1;
        }
        if (c == '\n') {
            buf[n++] = '\n';
            break;
        }
        if (n >= cap - 2u) {
            snprintf(why, why_len, "line longer than %d characters", CANDUMP_LINE_MAX);
            return -1;
        }
        buf[n++] = (char)c;
    }
    buf[n] = '\0';
    if (c == EOF && ferror(f)) {
        snprintf(why, why_len, "read error");
        return -1;
    }
    return (c == EOF && n == 0) ? 0 : 1;
}

int candump_reader_next(candump_reader_t *rd, candump_record_t *out, char *err, size_t err_len)
{
    /* CANDUMP_LINE_MAX characters before the '\n', the '\n', the NUL */
    char line[CANDUMP_LINE_MAX + 2];
    char why[160];
    for (;;) {
        int rc = read_line(rd->file, line, sizeof line, why, sizeof why);
        if (rc == 0) {
            return 0;
        }
        ++rd->line;
        if (rc > 0) {
            rc = candump_parse_line(line, out, why, sizeof why);
        }
        if (rc < 0) {
            snprintf(err, err_len, "%s:%u: %s", rd->path, rd->line, why);
            return -1;
        }
        if (rc == 0) {
            continue;
        }
        if (rd->have_last && out->t_ns < rd->last_t_ns) {
            snprintf(err, err_len, "%s:%u: timestamp earlier than the line before (lines must be in time order)",
                     rd->path, rd->line);
            return -1;
        }
        rd->have_last = true;
        rd->last_t_ns = out->t_ns;
        return 1;
    }
}

void candump_reader_close(candump_reader_t *rd)
{
    if (rd->file != NULL) {
        fclose(rd->file);
        rd->file = NULL;
    }
}
