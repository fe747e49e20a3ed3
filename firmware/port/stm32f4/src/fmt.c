/* SPDX-License-Identifier: MIT */
/* fmt.c - tiny integer-only formatter, see fmt.h. */
#include "fmt.h"

#include <stdbool.h>

typedef struct {
    char *buf;
    size_t cap;
    size_t len;
} out_t;

static void put(out_t *o, char c)
{
    if (o->len + 1u < o->cap) {
        o->buf[o->len] = c;
    }
    o->len++;
}

static void put_number(out_t *o, uint32_t mag, bool negative, uint32_t base,
                       bool upper, unsigned width, bool zero_pad)
{
    char digits[12];
    unsigned n = 0u;
    const char *set = upper ? "0123456789ABCDEF" : "0123456789abcdef";
    do {
        digits[n++] = set[mag % base];
        mag /= base;
    } while (mag != 0u);
    unsigned len = n + (negative ? 1u : 0u);
    if (negative && zero_pad) {
        put(o, '-');
    }
    for (; len < width; len++) {
        put(o, zero_pad ? '0' : ' ');
    }
    if (negative && !zero_pad) {
        put(o, '-');
    }
    while (n > 0u) {
        put(o, digits[--n]);
    }
}

size_t fmt_vformat(char *buf, size_t cap, const char *format, va_list ap)
{
    out_t o = {buf, cap, 0u};
    for (const char *p = format; *p != '\0'; p++) {
        if (*p != '%') {
            put(&o, *p);
            continue;
        }
        p++;
        bool zero_pad = false;
        unsigned width = 0u;
        if (*p == '0') {
            zero_pad = true;
            p++;
        }
        while (*p >= '0' && *p <= '9') {
            width = width * 10u + (unsigned)(*p - '0');
            if (width > 20u) {
                width = 20u;
            }
            p++;
        }
        if (*p == 'l') {
            p++;
        }
        switch (*p) {
        case 'd':
        case 'i': {
            const int v = va_arg(ap, int);
            /* magnitude computed in unsigned: -INT_MIN does not overflow */
            const uint32_t mag = v < 0 ? 0u - (uint32_t)v : (uint32_t)v;
            put_number(&o, mag, v < 0, 10u, false, width, zero_pad);
            break;
        }
        case 'u':
            put_number(&o, va_arg(ap, unsigned), false, 10u, false, width, zero_pad);
            break;
        case 'x':
        case 'X':
            put_number(&o, va_arg(ap, unsigned), false, 16u, *p == 'X', width, zero_pad);
            break;
        case 'c':
            put(&o, (char)va_arg(ap, int));
            break;
        case 's': {
            const char *s = va_arg(ap, const char *);
            if (s == NULL) {
                s = "(null)";
            }
            while (*s != '\0') {
                put(&o, *s++);
            }
            break;
        }
        case '%':
            put(&o, '%');
            break;
        case '\0':
            p--; /* lone '%' at the end: stop at the terminator */
            break;
        default: /* unknown conversion: copy it, visible in the log */
            put(&o, '%');
            put(&o, *p);
            break;
        }
    }
    if (cap > 0u) {
        o.buf[o.len < cap ? o.len : cap - 1u] = '\0';
    }
    return o.len < cap ? o.len : (cap > 0u ? cap - 1u : 0u);
}

size_t fmt_format(char *buf, size_t cap, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    const size_t n = fmt_vformat(buf, cap, format, ap);
    va_end(ap);
    return n;
}

const char *fmt_fx(char *buf, fx_t value)
{
    /* |value| / 65536 with 4 decimals: round(|value| * 10000 / 65536). */
    const bool negative = value < 0;
    const uint64_t mag = negative ? (uint64_t)(-(int64_t)value) : (uint64_t)value;
    const uint64_t scaled = (mag * 10000u + 32768u) >> 16;
    (void)fmt_format(buf, 13u, "%s%u.%04u", (negative && scaled != 0u) ? "-" : "",
                     (unsigned)(scaled / 10000u), (unsigned)(scaled % 10000u));
    return buf;
}
