/* SPDX-License-Identifier: MIT */
/*
 * port.h - what main.c and startup.c share: the fatal handler (motors off,
 * fault LED, a log line, then the watchdog resets) and the stack high-water
 * mark, and the core's assertion hook the port implements with them.
 */
#ifndef SWIPENAV_PORT_H
#define SWIPENAV_PORT_H

#include <stdint.h>

/* Does not return. */
void port_fatal(const char *what, uint32_t a, uint32_t b) __attribute__((noreturn));

/* Bytes of the stack ever used (startup.c paints it at reset). */
uint32_t stack_high_water_bytes(void);

#endif
