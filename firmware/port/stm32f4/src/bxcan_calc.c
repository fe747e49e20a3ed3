/* SPDX-License-Identifier: MIT */
/* bxcan_calc.c - pure arithmetic of the bxCAN driver, see bxcan_calc.h. */
#include "bxcan_calc.h"

#include "regs_bits_bxcan.h"

static uint32_t abs_diff(uint32_t a, uint32_t b) { return a > b ? a - b : b - a; }

int bxcan_timing_compute(uint32_t pclk_hz, uint32_t bitrate_bps,
                         uint16_t sample_point_permille, bxcan_timing_t *out)
{
    if (pclk_hz == 0u || bitrate_bps == 0u || sample_point_permille == 0u ||
        sample_point_permille >= 1000u) {
        return -1;
    }
    bool found = false;
    bxcan_timing_t best = {0u, 0u, 0u, 0u, 0u, 0u};
    uint32_t best_err = 0u;
    /* From many quanta to few: on equal sample-point error the first (finest)
     * candidate is kept. */
    for (uint32_t tq = BXCAN_TQ_MAX; tq >= BXCAN_TQ_MIN; tq--) {
        const uint64_t per_bit = (uint64_t)bitrate_bps * tq;
        if (per_bit > pclk_hz || pclk_hz % per_bit != 0u) {
            continue; /* this quanta count cannot give the bit rate exactly */
        }
        const uint32_t brp = (uint32_t)(pclk_hz / per_bit);
        if (brp < 1u || brp > 1024u) {
            continue;
        }
        /* Sample point (1 + ts1) / tq: try the two ts1 around the target. */
        const uint32_t ideal_x1000 = (uint32_t)sample_point_permille * tq; /* (1+ts1)*1000 */
        const uint32_t lo = ideal_x1000 / 1000u;
        for (uint32_t one_plus_ts1 = lo; one_plus_ts1 <= lo + 1u; one_plus_ts1++) {
            if (one_plus_ts1 < 2u) {
                continue;
            }
            const uint32_t ts1 = one_plus_ts1 - 1u;
            if (ts1 > 16u || one_plus_ts1 >= tq) {
                continue;
            }
            const uint32_t ts2 = tq - one_plus_ts1;
            if (ts2 < 1u || ts2 > 8u) {
                continue;
            }
            const uint32_t sp = (one_plus_ts1 * 1000u + tq / 2u) / tq;
            const uint32_t err = abs_diff(sp, sample_point_permille);
            if (!found || err < best_err) {
                found = true;
                best_err = err;
                best.brp = (uint16_t)brp;
                best.ts1 = (uint8_t)ts1;
                best.ts2 = (uint8_t)ts2;
                best.sjw = (uint8_t)(ts2 < 4u ? ts2 : 4u);
                best.tq_per_bit = (uint8_t)tq;
                best.sample_point_permille = (uint16_t)sp;
            }
        }
    }
    if (!found) {
        return -1;
    }
    *out = best;
    return 0;
}

uint32_t bxcan_timing_btr(const bxcan_timing_t *t, bool loopback, bool silent)
{
    uint32_t btr = ((uint32_t)(t->sjw - 1u) << BXCAN_BTR_SJW_POS) |
                   ((uint32_t)(t->ts2 - 1u) << BXCAN_BTR_TS2_POS) |
                   ((uint32_t)(t->ts1 - 1u) << BXCAN_BTR_TS1_POS) |
                   ((uint32_t)(t->brp - 1u) & BXCAN_BTR_BRP_MASK);
    if (loopback) {
        btr |= BXCAN_BTR_LBKM;
    }
    if (silent) {
        btr |= BXCAN_BTR_SILM;
    }
    return btr;
}

void bxcan_filter_mask32_for_node(uint8_t node_id, uint32_t *fr1, uint32_t *fr2)
{
    const uint32_t stid = ((uint32_t)node_id & 0x3Fu) << 5; /* command bits 0 */
    *fr1 = stid << BXCAN_F32_STID_POS;             /* IDE = 0, RTR = 0 */
    *fr2 = (0x7E0u << BXCAN_F32_STID_POS) |        /* node bits must match */
           BXCAN_F32_IDE | BXCAN_F32_RTR;          /* standard data frames only */
}

static uint32_t f16_of(uint16_t std_id)
{
    return ((uint32_t)std_id & 0x7FFu) << BXCAN_F16_STID_POS; /* RTR 0, IDE 0 */
}

uint32_t bxcan_filter_list16(const uint16_t *std_ids, uint32_t n,
                             uint32_t (*fr)[2], uint32_t max_banks)
{
    if (n == 0u || n > 4u * max_banks) {
        return 0u;
    }
    const uint32_t banks = (n + 3u) / 4u;
    for (uint32_t b = 0u; b < banks; b++) {
        uint32_t v[4];
        for (uint32_t k = 0u; k < 4u; k++) {
            const uint32_t i = 4u * b + k;
            v[k] = f16_of(std_ids[i < n ? i : n - 1u]);
        }
        fr[b][0] = v[0] | (v[1] << 16);
        fr[b][1] = v[2] | (v[3] << 16);
    }
    return banks;
}

bool bxcan_filter_mask32_accepts(uint32_t fr1, uint32_t fr2, uint16_t std_id,
                                 bool ide, bool rtr)
{
    const uint32_t frame = (((uint32_t)std_id & 0x7FFu) << BXCAN_F32_STID_POS) |
                           (ide ? BXCAN_F32_IDE : 0u) | (rtr ? BXCAN_F32_RTR : 0u);
    return ((frame ^ fr1) & fr2) == 0u;
}

bool bxcan_filter_list16_accepts(uint32_t fr1, uint32_t fr2, uint16_t std_id,
                                 bool ide, bool rtr)
{
    const uint32_t frame = f16_of(std_id) | (ide ? BXCAN_F16_IDE : 0u) |
                           (rtr ? BXCAN_F16_RTR : 0u);
    return frame == (fr1 & 0xFFFFu) || frame == (fr1 >> 16) ||
           frame == (fr2 & 0xFFFFu) || frame == (fr2 >> 16);
}

void bxcan_pack_tx(const can_frame_t *frame, bxcan_mailbox_words_t *w)
{
    const uint8_t dlc = frame->dlc > 8u ? 8u : frame->dlc;
    uint8_t d[8] = {0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u};
    for (uint8_t i = 0u; i < dlc; i++) {
        d[i] = frame->data[i];
    }
    w->ir = ((uint32_t)frame->id & 0x7FFu) << BXCAN_MB_STID_POS; /* IDE 0, RTR 0 */
    w->dtr = dlc;
    w->dlr = (uint32_t)d[0] | ((uint32_t)d[1] << 8) | ((uint32_t)d[2] << 16) | ((uint32_t)d[3] << 24);
    w->dhr = (uint32_t)d[4] | ((uint32_t)d[5] << 8) | ((uint32_t)d[6] << 16) | ((uint32_t)d[7] << 24);
}

bool bxcan_unpack_rx(const bxcan_mailbox_words_t *w, can_frame_t *frame)
{
    if ((w->ir & (BXCAN_MB_IDE | BXCAN_MB_RTR)) != 0u) {
        return false;
    }
    uint32_t dlc = w->dtr & 0xFu;
    if (dlc > 8u) {
        dlc = 8u;
    }
    frame->id = (uint16_t)((w->ir >> BXCAN_MB_STID_POS) & 0x7FFu);
    frame->dlc = (uint8_t)dlc;
    for (uint32_t i = 0u; i < 4u; i++) {
        frame->data[i] = (uint8_t)(w->dlr >> (8u * i));
        frame->data[4u + i] = (uint8_t)(w->dhr >> (8u * i));
    }
    return true;
}

static uint8_t sat8(uint32_t v) { return (uint8_t)(v > 255u ? 255u : v); }

void bxcan_health_from_esr(uint32_t esr, uint32_t bus_off_events,
                           uint32_t rx_dropped, can_health_t *out)
{
    out->tx_error_count = (uint8_t)(esr >> BXCAN_ESR_TEC_POS);
    out->rx_error_count = (uint8_t)(esr >> BXCAN_ESR_REC_POS);
    out->bus_off_count = sat8(bus_off_events);
    out->rx_dropped = sat8(rx_dropped);
    out->error_passive_or_warning = (esr & (BXCAN_ESR_EWGF | BXCAN_ESR_EPVF)) != 0u;
    out->bus_off = (esr & BXCAN_ESR_BOFF) != 0u;
}
