/* SPDX-License-Identifier: MIT */
/* test_port_logic.c - encoder wrap-around extension, H-bridge command
 * mapping, IWDG prescaler/reload, USART BRR
 * (firmware/port/stm32f4/src/port_logic.c). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <stdint.h>
#include <stdlib.h>

#include "port_logic.h"

static void test_encoder_counts_forward_across_the_16_bit_wrap(void **state)
{
    (void)state;
    encoder_ext_t e;
    encoder_ext_init(&e, 65530u, false);
    assert_int_equal(encoder_ext_update(&e, 65535u), 5u);
    assert_int_equal(encoder_ext_update(&e, 0u), 6u);      /* 65535 -> 0 is +1 */
    assert_int_equal(encoder_ext_update(&e, 10u), 16u);
}

static void test_encoder_counts_backward_across_the_wrap_into_2_pow_32(void **state)
{
    (void)state;
    encoder_ext_t e;
    encoder_ext_init(&e, 2u, false);
    assert_int_equal(encoder_ext_update(&e, 0u), (uint32_t)-2);
    assert_int_equal(encoder_ext_update(&e, 65535u), (uint32_t)-3); /* 0 -> 65535 is -1 */
    assert_int_equal(encoder_ext_update(&e, 65535u - 32767u), (uint32_t)-3 - 32767u);
}

static void test_encoder_follows_a_long_random_motion_exactly(void **state)
{
    (void)state;
    srand(11);
    for (int inv = 0; inv < 2; inv++) {
        encoder_ext_t e;
        int64_t truth = 0;            /* true position in counts */
        uint16_t hw = 12345u;         /* the timer's CNT */
        encoder_ext_init(&e, hw, inv != 0);
        for (int k = 0; k < 200000; k++) {
            const int32_t step = (rand() % 65535) - 32767; /* |step| <= 32767 per read */
            truth += step;
            hw = (uint16_t)(hw + (uint16_t)step);
            const uint32_t got = encoder_ext_update(&e, hw);
            const uint32_t want = (uint32_t)(uint64_t)(inv ? -truth : truth);
            assert_int_equal(got, want);
        }
    }
}

static void hb(fx_t volts, fx_t supply, uint32_t period, bool invert, hbridge_cmd_t *c)
{
    hbridge_scale_t s;
    hbridge_scale_set(&s, supply, period);
    hbridge_from_voltage(volts, &s, invert, c);
}

/* The exact conversion, with the division: (|v| period + supply / 2) /
 * supply, clipped to period; checked against hbridge_from_voltage. */
static void expect_exact_compare(fx_t volts, fx_t supply, uint32_t period)
{
    const uint64_t mag = (uint64_t)(volts < 0 ? -(int64_t)volts : (int64_t)volts);
    uint64_t want = (mag * period + (uint64_t)supply / 2u) / (uint64_t)supply;
    hbridge_cmd_t c;
    if (want > period) want = period;
    hb(volts, supply, period, false, &c);
    if (c.compare != want) {
        fail_msg("|v| %llu supply %d period %u: compare %u, want %llu", (unsigned long long)mag, (int)supply,
                 (unsigned)period, (unsigned)c.compare, (unsigned long long)want);
    }
}

static void test_hbridge_maps_volts_to_duty_and_direction(void **state)
{
    (void)state;
    const fx_t v12 = 12 * FX_ONE;
    hbridge_cmd_t c;
    hb(0, v12, 8400u, false, &c);
    assert_int_equal(c.dir, HBRIDGE_COAST);
    assert_int_equal(c.compare, 0u);
    hb(6 * FX_ONE, v12, 8400u, false, &c);
    assert_int_equal(c.dir, HBRIDGE_FORWARD);
    assert_int_equal(c.compare, 4200u);
    hb(-12 * FX_ONE, v12, 8400u, false, &c);
    assert_int_equal(c.dir, HBRIDGE_REVERSE);
    assert_int_equal(c.compare, 8400u);
    hb(100 * FX_ONE, v12, 8400u, false, &c); /* above the supply: full duty */
    assert_int_equal(c.compare, 8400u);
    hb(3 * FX_ONE, v12, 8400u, true, &c);  /* mirrored motor */
    assert_int_equal(c.dir, HBRIDGE_REVERSE);
    assert_int_equal(c.compare, 2100u);
    hb(1, v12, 8400u, false, &c);           /* 15 uV rounds to duty 0 */
    assert_int_equal(c.dir, HBRIDGE_FORWARD);
    assert_int_equal(c.compare, 0u);
    hb(INT32_MIN, v12, 8400u, false, &c);   /* no overflow at the extreme */
    assert_int_equal(c.compare, 8400u);
    hb(6 * FX_ONE, 0, 8400u, false, &c);    /* no supply: coast */
    assert_int_equal(c.dir, HBRIDGE_COAST);
    assert_int_equal(c.compare, 0u);
}

/* The division-free conversion against the exact one,
 * (|v| period + supply / 2) / supply clipped to period, over random and
 * edge supplies, periods and voltages (supply 1 LSB to 2^31 - 1, period
 * 1 to 2^17 - 1, |v| around the supply and around every half step), and on
 * a small grid exhaustively. */
static void test_hbridge_without_division_equals_exact_rounding(void **state)
{
    (void)state;
    const fx_t supplies[] = { 1, 2, 3, 7, 12 * FX_ONE, 24 * FX_ONE + 1, INT32_MAX };
    const uint32_t periods[] = { 1u, 2u, 8400u, 65535u, 131071u };
    uint64_t x = 0x5EEDB1DCE0FFu;
    long t;
    /* every |v| below the supply on a small grid: catches the exact steps
     * (|v| period / supply an integer while k is not exact, e.g. 3 * 2 / 6) */
    for (fx_t supply = 1; supply <= 160; ++supply) {
        for (uint32_t period = 1u; period <= 48u; ++period) {
            for (fx_t mag = 1; mag <= supply; ++mag) {
                expect_exact_compare(mag, supply, period);
            }
        }
    }
    for (t = 0; t < 3000000; ++t) {
        x ^= x >> 12; x ^= x << 25; x ^= x >> 27;
        const uint64_t r = x * 2685821657736338717u;
        const fx_t supply = (t & 3) ? (fx_t)(1u + (uint32_t)(r >> 33) % (uint32_t)INT32_MAX)
                                    : supplies[(r >> 8) % 7u];
        const uint32_t period = (t & 4) ? (uint32_t)(1u + (r >> 20) % 131071u) : periods[(r >> 4) % 5u];
        int64_t mag;
        switch (t % 3) {
        case 0: mag = (int64_t)((r >> 1) & 0x7FFFFFFFu); break;               /* anywhere */
        case 1: mag = (int64_t)supply + (int64_t)(r % 7u) - 3; break;          /* at the supply */
        default: /* next to a half step: |v| = (2j + 1) supply / (2 period) */
            mag = (int64_t)(((2u * (r % period) + 1u) * (uint64_t)supply) / (2u * (uint64_t)period)) +
                  (int64_t)((r >> 40) % 3u) - 1;
            break;
        }
        if (mag < 1) mag = 1;
        if (mag > INT32_MAX) mag = INT32_MAX;
        expect_exact_compare((fx_t)((t & 8) ? -mag : mag), supply, period);
    }
}

static void test_iwdg_picks_the_finest_prescaler_that_reaches_the_timeout(void **state)
{
    (void)state;
    uint8_t pr;
    uint16_t rlr;
    assert_int_equal(iwdg_compute(32000u, 100u, &pr, &rlr), 0);
    assert_int_equal(pr, 0);
    assert_int_equal(rlr, 799);
    assert_int_equal(iwdg_compute(32000u, 1000u, &pr, &rlr), 0);
    assert_int_equal(pr, 1);
    assert_int_equal(rlr, 3999);
    for (uint32_t ms = 1u; ms <= 32000u; ms += 37u) {
        assert_int_equal(iwdg_compute(32000u, ms, &pr, &rlr), 0);
        assert_true(pr <= 6 && rlr <= 4095);
        /* t = 4 * 2^pr * (rlr + 1) / f within half a watchdog count */
        const int64_t t_us = (int64_t)(4u << pr) * (rlr + 1u) * 1000000 / 32000;
        const int64_t res_us = (int64_t)(4u << pr) * 1000000 / 32000;
        assert_true(llabs(t_us - (int64_t)ms * 1000) <= res_us / 2 + 1);
        if (pr > 0) { /* a finer prescaler would not reach the timeout */
            const uint64_t finer = ((uint64_t)ms * 32000u + 500u * (4u << (pr - 1))) / (1000u * (4u << (pr - 1)));
            assert_true(finer > 4096u);
        }
    }
    assert_int_equal(iwdg_compute(32000u, 0u, &pr, &rlr), -1);
    assert_int_equal(iwdg_compute(32000u, 40000u, &pr, &rlr), -1); /* > 4096 * 256 / 32 kHz */
    assert_int_equal(iwdg_compute(0u, 100u, &pr, &rlr), -1);
}

static void test_usart_brr_rounds_pclk_over_baud_and_rejects_the_unreachable(void **state)
{
    (void)state;
    assert_int_equal(usart_brr(42000000u, 115200u), 365u);  /* 0x16D: 115068 baud, -0.11 % */
    assert_int_equal(usart_brr(16000000u, 115200u), 139u);
    assert_int_equal(usart_brr(16000000u, 9600u), 1667u);
    assert_int_equal(usart_brr(16000000u, 2000000u), 0u);   /* below 16: not with OVER8 = 0 */
    assert_int_equal(usart_brr(42000000u, 0u), 0u);
    assert_int_equal(usart_brr(168000000u, 300u), 0u);      /* above 65535 */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_encoder_counts_forward_across_the_16_bit_wrap),
        cmocka_unit_test(test_encoder_counts_backward_across_the_wrap_into_2_pow_32),
        cmocka_unit_test(test_encoder_follows_a_long_random_motion_exactly),
        cmocka_unit_test(test_hbridge_maps_volts_to_duty_and_direction),
        cmocka_unit_test(test_hbridge_without_division_equals_exact_rounding),
        cmocka_unit_test(test_iwdg_picks_the_finest_prescaler_that_reaches_the_timeout),
        cmocka_unit_test(test_usart_brr_rounds_pclk_over_baud_and_rejects_the_unreachable),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
