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

void hbridge_from_voltage(fx_t volts, fx_t supply_v, uint32_t period, bool invert,
                          hbridge_cmd_t *out)
{
    int64_t v = invert ? -(int64_t)volts : (int64_t)volts;
    if (v == 0 || supply_v <= 0) {
        out->compare = 0u;
        out->dir = HBRIDGE_COAST;
        return;
    }
    out->dir = v > 0 ? HBRIDGE_FORWARD : HBRIDGE_REVERSE;
    const uint64_t mag = (uint64_t)(v > 0 ? v : -v);
    /* compare = round(|v| * period / supply); |v| < 2^31, period < 2^17:
     * the product fits 48 bits. */
    uint64_t c = (mag * period + (uint64_t)supply_v / 2u) / (uint64_t)supply_v;
    if (c > period) {
        c = period;
    }
    out->compare = (uint32_t)c;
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
