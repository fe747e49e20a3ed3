/* SPDX-License-Identifier: MIT */
/*
 * fmt.h - a tiny printf-like formatter for the USART debug log. newlib-nano's
 * printf pulls in several KiB and its float support would drag soft-float
 * helpers into the image; the log needs only integers and strings.
 *
 * Conversions: %d %i %u %x %X %s %c %%, with an optional '0' flag and a
 * field width (1..20), and an ignored 'l' length modifier (long is 32 bits on
 * the target; arguments are read as int/unsigned int either way).
 * The output is always NUL-terminated and truncated to fit cap.
 */
#ifndef SWIPENAV_FMT_H
#define SWIPENAV_FMT_H

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include "fx.h"

/* Returns the number of characters written (without the NUL). */
size_t fmt_vformat(char *buf, size_t cap, const char *format, va_list ap);
size_t fmt_format(char *buf, size_t cap, const char *format, ...)
    __attribute__((format(printf, 3, 4)));

/* A Q16.16 value as a decimal with 4 fraction digits, rounded to nearest
 * ("-1.2500"); buf needs 13 bytes. Returns buf. */
const char *fmt_fx(char *buf, fx_t value);

#endif
