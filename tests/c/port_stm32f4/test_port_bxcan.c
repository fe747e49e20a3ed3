/* SPDX-License-Identifier: MIT */
/* test_port_bxcan.c - the pure arithmetic of the bxCAN driver
 * (firmware/port/stm32f4/src/bxcan_calc.c): bit timing and CAN_BTR,
 * acceptance filter values, mailbox words, error status. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "bxcan_calc.h"

static uint32_t sp_err(uint32_t one_plus_ts1, uint32_t tq, uint32_t target)
{
    const uint32_t sp = (one_plus_ts1 * 1000u + tq / 2u) / tq;
    return sp > target ? sp - target : target - sp;
}

/* Oracle: the smallest sample-point error any legal exact setting reaches. */
static int best_possible_error(uint32_t pclk, uint32_t rate, uint32_t target)
{
    int best = -1;
    for (uint32_t brp = 1; brp <= 1024u; brp++) {
        for (uint32_t ts1 = 1; ts1 <= 16u; ts1++) {
            for (uint32_t ts2 = 1; ts2 <= 8u; ts2++) {
                const uint32_t tq = 1u + ts1 + ts2;
                if (tq < BXCAN_TQ_MIN || (uint64_t)brp * tq * rate != pclk) {
                    continue;
                }
                const int e = (int)sp_err(1u + ts1, tq, target);
                if (best < 0 || e < best) {
                    best = e;
                }
            }
        }
    }
    return best;
}

static void test_500k_at_42mhz_is_brp6_ts1_11_ts2_2_btr_0x011a0005(void **state)
{
    (void)state;
    bxcan_timing_t t;
    assert_int_equal(bxcan_timing_compute(42000000u, 500000u, 875u, &t), 0);
    assert_int_equal(t.brp, 6);
    assert_int_equal(t.ts1, 11);
    assert_int_equal(t.ts2, 2);
    assert_int_equal(t.sjw, 2);
    assert_int_equal(t.tq_per_bit, 14);
    assert_int_equal(t.sample_point_permille, 857);
    assert_int_equal(bxcan_timing_btr(&t, false, false), 0x011A0005u);
    assert_int_equal(bxcan_timing_btr(&t, true, true), 0xC11A0005u);
}

static void test_every_standard_rate_is_exact_legal_and_as_close_to_875_as_possible(void **state)
{
    (void)state;
    const uint32_t clocks[] = {42000000u, 16000000u, 45000000u, 8000000u};
    const uint32_t rates[] = {1000000u, 500000u, 250000u, 125000u, 100000u, 50000u, 20000u, 10000u};
    for (size_t c = 0; c < sizeof clocks / sizeof clocks[0]; c++) {
        for (size_t r = 0; r < sizeof rates / sizeof rates[0]; r++) {
            bxcan_timing_t t;
            const int best = best_possible_error(clocks[c], rates[r], 875u);
            const int rc = bxcan_timing_compute(clocks[c], rates[r], 875u, &t);
            if (best < 0) {
                assert_int_equal(rc, -1);
                continue;
            }
            assert_int_equal(rc, 0);
            /* exact bit rate, legal register ranges */
            assert_int_equal((uint64_t)t.brp * t.tq_per_bit * rates[r], clocks[c]);
            assert_true(t.ts1 >= 1 && t.ts1 <= 16 && t.ts2 >= 1 && t.ts2 <= 8);
            assert_true(t.sjw >= 1 && t.sjw <= 4 && t.sjw <= t.ts2);
            assert_int_equal(t.tq_per_bit, 1 + t.ts1 + t.ts2);
            assert_int_equal((int)sp_err(1u + t.ts1, t.tq_per_bit, 875u), best);
            /* the BTR fields read back */
            const uint32_t btr = bxcan_timing_btr(&t, false, false);
            assert_int_equal((btr & 0x3FFu) + 1u, t.brp);
            assert_int_equal(((btr >> 16) & 0xFu) + 1u, t.ts1);
            assert_int_equal(((btr >> 20) & 0x7u) + 1u, t.ts2);
            assert_int_equal(((btr >> 24) & 0x3u) + 1u, t.sjw);
        }
    }
}

static void test_unreachable_or_zero_bit_rates_are_refused_without_touching_output(void **state)
{
    (void)state;
    bxcan_timing_t t;
    memset(&t, 0x5A, sizeof t);
    const bxcan_timing_t before = t;
    assert_int_equal(bxcan_timing_compute(42000000u, 33333u, 875u, &t), -1); /* not exact */
    assert_int_equal(bxcan_timing_compute(42000000u, 0u, 875u, &t), -1);
    assert_int_equal(bxcan_timing_compute(0u, 500000u, 875u, &t), -1);
    assert_int_equal(bxcan_timing_compute(42000000u, 500000u, 1000u, &t), -1);
    assert_int_equal(bxcan_timing_compute(7000000u, 1000000u, 875u, &t), -1); /* only 7 tq per bit */
    assert_memory_equal(&t, &before, sizeof t);
}

static void test_mask32_filter_accepts_exactly_the_nodes_32_standard_data_ids(void **state)
{
    (void)state;
    const uint8_t nodes[] = {0u, 3u, 17u, 63u};
    for (size_t n = 0; n < sizeof nodes; n++) {
        uint32_t fr1, fr2;
        bxcan_filter_mask32_for_node(nodes[n], &fr1, &fr2);
        unsigned accepted = 0;
        for (uint16_t id = 0; id < 2048u; id++) {
            for (int ide = 0; ide < 2; ide++) {
                for (int rtr = 0; rtr < 2; rtr++) {
                    const bool want = (id >> 5) == nodes[n] && !ide && !rtr;
                    const bool got = bxcan_filter_mask32_accepts(fr1, fr2, id, ide, rtr);
                    assert_int_equal(got, want);
                    accepted += got;
                }
            }
        }
        assert_int_equal(accepted, 32u);
    }
    uint32_t fr1, fr2;
    bxcan_filter_mask32_for_node(63u, &fr1, &fr2);
    assert_int_equal(fr1, 0xFC000000u);
    assert_int_equal(fr2, 0xFC000006u);
}

static void test_list16_filter_holds_four_ids_per_bank_and_accepts_only_them(void **state)
{
    (void)state;
    const uint16_t ids[] = {0x61, 0x62, 0x63, 0x64, 0x65, 0x66}; /* node 3, commands 1..6 */
    uint32_t fr[4][2];
    assert_int_equal(bxcan_filter_list16(ids, 6u, fr, 4u), 2u);
    assert_int_equal(fr[0][0], (0x61u << 5) | (0x62u << 21));
    for (uint16_t id = 0; id < 2048u; id++) {
        const bool got = bxcan_filter_list16_accepts(fr[0][0], fr[0][1], id, false, false) ||
                         bxcan_filter_list16_accepts(fr[1][0], fr[1][1], id, false, false);
        assert_int_equal(got, id >= 0x61 && id <= 0x66);
        assert_false(bxcan_filter_list16_accepts(fr[0][0], fr[0][1], id, false, true));
        assert_false(bxcan_filter_list16_accepts(fr[1][0], fr[1][1], id, true, false));
    }
    assert_int_equal(bxcan_filter_list16(ids, 0u, fr, 4u), 0u);
    assert_int_equal(bxcan_filter_list16(ids, 6u, fr, 1u), 0u); /* does not fit one bank */
}

static void test_tx_words_and_rx_unpack_round_trip_little_endian(void **state)
{
    (void)state;
    srand(5);
    for (int k = 0; k < 2000; k++) {
        can_frame_t f;
        memset(&f, 0, sizeof f);
        f.id = (uint16_t)(rand() & 0x7FF);
        f.dlc = (uint8_t)(rand() % 9);
        for (int i = 0; i < f.dlc; i++) {
            f.data[i] = (uint8_t)rand();
        }
        bxcan_mailbox_words_t w;
        bxcan_pack_tx(&f, &w);
        assert_int_equal(w.ir >> 21, f.id);
        assert_int_equal(w.ir & 0x1FFFFFu, 0u); /* IDE, RTR, TXRQ clear */
        assert_int_equal(w.dtr, f.dlc);
        if (f.dlc > 0) {
            assert_int_equal(w.dlr & 0xFFu, f.data[0]);
        }
        can_frame_t back;
        assert_true(bxcan_unpack_rx(&w, &back));
        assert_int_equal(back.id, f.id);
        assert_int_equal(back.dlc, f.dlc);
        assert_memory_equal(back.data, f.data, f.dlc);
    }
}

static void test_rx_refuses_extended_and_remote_frames_and_clamps_dlc_above_8(void **state)
{
    (void)state;
    can_frame_t f;
    bxcan_mailbox_words_t w = {(0x123u << 21) | (1u << 2), 8u, 0u, 0u};
    assert_false(bxcan_unpack_rx(&w, &f));
    w.ir = (0x123u << 21) | (1u << 1);
    assert_false(bxcan_unpack_rx(&w, &f));
    w.ir = 0x123u << 21;
    w.dtr = 15u;
    w.dlr = 0x04030201u;
    w.dhr = 0x08070605u;
    assert_true(bxcan_unpack_rx(&w, &f));
    assert_int_equal(f.dlc, 8);
    assert_int_equal(f.data[7], 8);
}

static void test_health_reads_tec_rec_flags_and_saturates_counters(void **state)
{
    (void)state;
    can_health_t h;
    bxcan_health_from_esr((200u << 24) | (130u << 16) | (1u << 1), 3u, 1000u, &h);
    assert_int_equal(h.rx_error_count, 200);
    assert_int_equal(h.tx_error_count, 130);
    assert_true(h.error_passive_or_warning);
    assert_false(h.bus_off);
    assert_int_equal(h.bus_off_count, 3);
    assert_int_equal(h.rx_dropped, 255);
    bxcan_health_from_esr(1u << 2, 300u, 0u, &h);
    assert_true(h.bus_off);
    assert_false(h.error_passive_or_warning);
    assert_int_equal(h.bus_off_count, 255);
    bxcan_health_from_esr(0u, 0u, 0u, &h);
    assert_false(h.bus_off || h.error_passive_or_warning || h.tx_error_count || h.rx_error_count);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_500k_at_42mhz_is_brp6_ts1_11_ts2_2_btr_0x011a0005),
        cmocka_unit_test(test_every_standard_rate_is_exact_legal_and_as_close_to_875_as_possible),
        cmocka_unit_test(test_unreachable_or_zero_bit_rates_are_refused_without_touching_output),
        cmocka_unit_test(test_mask32_filter_accepts_exactly_the_nodes_32_standard_data_ids),
        cmocka_unit_test(test_list16_filter_holds_four_ids_per_bank_and_accepts_only_them),
        cmocka_unit_test(test_tx_words_and_rx_unpack_round_trip_little_endian),
        cmocka_unit_test(test_rx_refuses_extended_and_remote_frames_and_clamps_dlc_above_8),
        cmocka_unit_test(test_health_reads_tec_rec_flags_and_saturates_counters),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
