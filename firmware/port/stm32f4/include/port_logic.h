/* SPDX-License-Identifier: MIT */
/*
 * port_logic.h - the small pure computations of the port, kept free of
 * register accesses so they are unit-tested natively (tests/c/port_stm32f4):
 * encoder count extension, H-bridge command mapping, watchdog timing.
 */
#ifndef SWIPENAV_PORT_LOGIC_H
#define SWIPENAV_PORT_LOGIC_H

#include <stdbool.h>
#include <stdint.h>

#include "fx.h"

/* ---- quadrature encoder, 16-bit timer -> 32-bit free-running count ----
 * TIM3/TIM8 count x4 quadrature edges in a 16-bit CNT that wraps at 65536.
 * Read once per 1 ms tick, the signed 16-bit difference of two reads is the
 * true motion as long as the wheel moves fewer than 32768 counts per tick
 * (at 4096 counts per wheel turn that is 8 turns per ms: never). The sum is
 * kept in a uint32_t that wraps modulo 2^32 as hal.h specifies; invert flips
 * the sign for an encoder mounted mirrored (the left wheel). */
typedef struct {
    uint16_t last_raw;
    uint32_t count;
    bool invert;
} encoder_ext_t;

void encoder_ext_init(encoder_ext_t *enc, uint16_t raw, bool invert);
/* Returns the extended count after folding in the new raw CNT value. */
uint32_t encoder_ext_update(encoder_ext_t *enc, uint16_t raw);

/* ---- H-bridge command (TB6612FNG: IN1/IN2 direction, PWM enable) ---- */
typedef enum { HBRIDGE_COAST = 0, HBRIDGE_FORWARD = 1, HBRIDGE_REVERSE = 2 } hbridge_dir_t;
typedef struct {
    uint32_t compare;     /* timer compare value, 0..period */
    hbridge_dir_t dir;
} hbridge_cmd_t;

/* The bridge's supply [V, Q16.16, > 0] and PWM period [timer counts,
 * < 2^17], with k = floor(period 2^32 / supply) so that the 1 kHz
 * conversion below needs no division (a 64-bit divide is a library call of
 * about 100 instructions on Cortex-M4). */
typedef struct {
    fx_t supply_v;
    uint32_t period;
    uint64_t k;
} hbridge_scale_t;
void hbridge_scale_set(hbridge_scale_t *s, fx_t supply_v, uint32_t period);

/* volts [V, Q16.16] on that bridge: duty = |volts| / supply (clipped to 1),
 * compare = round(duty * period), half up. Zero volts, or a supply <= 0,
 * coasts (both inputs low). */
void hbridge_from_voltage(fx_t volts, const hbridge_scale_t *s, bool invert, hbridge_cmd_t *out);

/* ---- independent watchdog (RM0090 21.3.3) ----
 * t = 4 * 2^pr * (rlr + 1) / f_LSI, pr 0..6, rlr 0..4095. Picks the smallest
 * prescaler (finest resolution) that reaches timeout_ms at the nominal LSI
 * frequency. Returns 0, or -1 when timeout_ms is 0 or beyond 4095 * 256 /
 * f_LSI. */
int iwdg_compute(uint32_t lsi_hz, uint32_t timeout_ms, uint8_t *pr, uint16_t *rlr);

/* ---- USART baud rate register (RM0090 30.6.3, OVER8 = 0) ----
 * baud = f_pclk / (16 * USARTDIV) and BRR holds USARTDIV in 12.4 fixed
 * point, so BRR = round(f_pclk / baud). Returns 0 when the result does not
 * fit BRR (16..65535) or baud is 0. */
uint32_t usart_brr(uint32_t pclk_hz, uint32_t baud);

#endif
