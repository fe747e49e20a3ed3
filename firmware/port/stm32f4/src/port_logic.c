/* SPDX-License-Identifier: MIT */
/* port_logic.c - pure computations of the port, see port_logic.h. */
#include "port_logic.h"

void encoder_ext_init(encoder_ext_t *enc, uint16_t raw, bool invert)
{
    enc->last_raw = raw;
    enc->count = 0u;
    enc->invert = invert;
}

uint32_t encoder_ext_update(encoder_ext_t *enc, uint16_t raw)
{
    /* Modulo-65536 difference, reinterpreted as signed in [-32768, 32767]
     * by explicit arithmetic (a cast to int16_t would be implementation
     * defined for values above 32767 in C99). */
    const uint32_t d = (uint32_t)(uint16_t)(raw - enc->last_raw);
    const int32_t delta = d >= 0x8000u ? (int32_t)d - 65536 : (int32_t)d;
    enc->last_raw = raw;
    /* Unsigned addition wraps modulo 2^32: the free-running count of hal.h. */
    if (enc->invert) {
        enc->count -= (uint32_t)delta;
    } else {
        enc->count += (uint32_t)delta;
    }
    return enc->count;
}

void hbridge_scale_set(hbridge_scale_t *s, fx_t supply_v, uint32_t period)
{
    s->supply_v = supply_v;
    s->period = period;
    /* k = floor(period 2^32 / supply): the one division, redone only when
     * the supply or the period changes. period < 2^17: k < 2^49. */
    s->k = supply_v > 0 ? ((uint64_t)period << 32) / (uint64_t)supply_v : 0u;
}

void hbridge_from_voltage(fx_t volts, const hbridge_scale_t *s, bool invert, hbridge_cmd_t *out)
{
    const int64_t v = invert ? -(int64_t)volts : (int64_t)volts;
    if (v == 0 || s->supply_v <= 0) {
        out->compare = 0u;
        out->dir = HBRIDGE_COAST;
        return;
    }
    out->dir = v > 0 ? HBRIDGE_FORWARD : HBRIDGE_REVERSE;
    const uint64_t mag = (uint64_t)(v > 0 ? v : -v);
    const uint64_t supply = (uint64_t)s->supply_v;
    if (mag >= supply) {
        out->compare = s->period; /* at or above the supply: full duty */
        return;
    }
    /* compare = round(mag period / supply), rounded as
     * (mag period + supply / 2) / supply, without dividing. With
     * k > period 2^32 / supply - 1, q = floor(mag k / 2^32) is the floor of
     * mag period / supply, or one below it when the true remainder r is
     * under mag supply / 2^32 < supply / 2. The remainder against q is r,
     * or r + supply in that case, so one test against ceil(supply / 2)
     * rounds both right: r + supply always passes (giving the floor, as r
     * rounds down), r passes exactly when it rounds up.
     * mag k < period 2^32 < 2^49, mag period < 2^48, rem < 2 supply. */
    uint64_t q = (mag * s->k) >> 32;
    const uint64_t rem = mag * s->period - q * supply;
    if (rem >= supply - supply / 2u) {
        q++;
    }
    out->compare = (uint32_t)q;
}

int iwdg_compute(uint32_t lsi_hz, uint32_t timeout_ms, uint8_t *pr, uint16_t *rlr)
{
    if (lsi_hz == 0u || timeout_ms == 0u) {
        return -1;
    }
    for (uint8_t p = 0u; p <= 6u; p++) {
        const uint64_t div = 4ull << p;
        /* counts = timeout * f / (1000 * div), rounded; rlr = counts - 1 */
        const uint64_t counts = ((uint64_t)timeout_ms * lsi_hz + 500u * div) / (1000u * div);
        if (counts >= 1u && counts <= 4096u) {
            *pr = p;
            *rlr = (uint16_t)(counts - 1u);
            return 0;
        }
    }
    return -1;
}

uint32_t usart_brr(uint32_t pclk_hz, uint32_t baud)
{
    if (baud == 0u) {
        return 0u;
    }
    const uint64_t brr = ((uint64_t)pclk_hz + baud / 2u) / baud;
    return (brr >= 16u && brr <= 0xFFFFu) ? (uint32_t)brr : 0u;
}
