/* SPDX-License-Identifier: MIT */
/*
 * bxcan_calc.h - the pure arithmetic of the bxCAN driver (RM0090 chapter 32),
 * kept apart from the register accesses so that it is unit-tested natively:
 * bit timing -> CAN_BTR, acceptance filter values, mailbox word packing, and
 * the error status register -> can_health_t.
 */
#ifndef SWIPENAV_BXCAN_CALC_H
#define SWIPENAV_BXCAN_CALC_H

#include <stdbool.h>
#include <stdint.h>

#include "hal.h"

/* ---- bit timing (RM0090 32.7.7, fig. 342) ----
 * One bit = SYNC_SEG (1 tq) + BS1 (TS1 tq) + BS2 (TS2 tq); tq = BRP / f_pclk1;
 * bit rate = f_pclk1 / (BRP * (1 + TS1 + TS2)); the sample point sits at the
 * end of BS1: (1 + TS1) / (1 + TS1 + TS2).
 * Hardware ranges: BRP 1..1024, TS1 1..16, TS2 1..8, SJW 1..4. */
#define BXCAN_TQ_MIN 8u    /* fewer quanta leave too coarse a sample point */
#define BXCAN_TQ_MAX 25u   /* 1 + 16 + 8 */
#define BXCAN_SAMPLE_POINT_DEFAULT_PERMILLE 875u /* CiA 301 recommendation */

typedef struct {
    uint16_t brp;          /* prescaler 1..1024 */
    uint8_t ts1;           /* BS1 in tq, 1..16 */
    uint8_t ts2;           /* BS2 in tq, 1..8 */
    uint8_t sjw;           /* resynchronisation jump width in tq, 1..4 */
    uint8_t tq_per_bit;    /* 1 + ts1 + ts2 */
    uint16_t sample_point_permille; /* (1 + ts1) * 1000 / tq_per_bit */
} bxcan_timing_t;

/* Exact bit timing for pclk_hz and bitrate_bps with the sample point nearest
 * sample_point_permille (ties: more quanta per bit, the finer resolution).
 * SJW = min(TS2, 4): the widest resynchronisation BS2 allows.
 * Returns 0, or -1 (out untouched) when no BRP/TS1/TS2 gives the bit rate
 * exactly with 8..25 quanta per bit, or an argument is 0. */
int bxcan_timing_compute(uint32_t pclk_hz, uint32_t bitrate_bps,
                         uint16_t sample_point_permille, bxcan_timing_t *out);

/* CAN_BTR value: SJW[25:24], TS2[22:20], TS1[19:16], BRP[9:0], each stored
 * minus one; loopback/silent set LBKM (bit 30) / SILM (bit 31). */
uint32_t bxcan_timing_btr(const bxcan_timing_t *t, bool loopback, bool silent);

/* ---- acceptance filters (RM0090 32.7.4, fig. 341) ----
 * A 32-bit filter register holds STID[10:0] in bits 31:21, EXID[17:0] in
 * 20:3, IDE in bit 2, RTR in bit 1. A 16-bit one: STID[10:0] in 15:5, RTR
 * in bit 4, IDE in bit 3, EXID[17:15] in 2:0. */

/* One bank in 32-bit identifier-mask mode that accepts exactly this node's 32
 * command ids (node_id << 5) | 0..31 as standard data frames: the upper six
 * STID bits must match, IDE and RTR must be 0, the lower five STID bits and
 * EXID are don't-care. */
void bxcan_filter_mask32_for_node(uint8_t node_id, uint32_t *fr1, uint32_t *fr2);

/* 16-bit identifier-list mode: four standard ids per bank (FR1 = id0 | id1 <<
 * 16, FR2 = id2 | id3 << 16); a short last bank repeats its last id. Fills
 * ceil(n / 4) banks of fr[bank][0..1]; returns that count (0 if n is 0 or
 * n > 4 * max_banks). */
uint32_t bxcan_filter_list16(const uint16_t *std_ids, uint32_t n,
                             uint32_t (*fr)[2], uint32_t max_banks);

/* What the filter hardware decides for a frame: software models of the two
 * modes above (used by the tests to check the register values). */
bool bxcan_filter_mask32_accepts(uint32_t fr1, uint32_t fr2, uint16_t std_id,
                                 bool ide, bool rtr);
bool bxcan_filter_list16_accepts(uint32_t fr1, uint32_t fr2, uint16_t std_id,
                                 bool ide, bool rtr);

/* ---- mailboxes (RM0090 32.9.3) ---- */
typedef struct {
    uint32_t ir;   /* TIxR without TXRQ / RIxR */
    uint32_t dtr;  /* DLC in 3:0 */
    uint32_t dlr;  /* data[0] in bits 7:0 ... data[3] in 31:24 */
    uint32_t dhr;  /* data[4] ... data[7] */
} bxcan_mailbox_words_t;

/* Standard-id data frame -> TX mailbox words (the driver sets TXRQ last). */
void bxcan_pack_tx(const can_frame_t *frame, bxcan_mailbox_words_t *w);
/* RX FIFO mailbox words -> frame. false for extended-id or remote frames
 * (this protocol uses neither; the filter already rejects them). A DLC of
 * 9..15 means 8 data bytes in classic CAN (ISO 11898-1). */
bool bxcan_unpack_rx(const bxcan_mailbox_words_t *w, can_frame_t *frame);

/* ---- error status (RM0090 32.9.2, CAN_ESR) ---- */
/* Counters and flags from CAN_ESR; bus_off_count and rx_dropped come from the
 * driver's own counters (saturating at 255 as BusHealth carries 8 bits). */
void bxcan_health_from_esr(uint32_t esr, uint32_t bus_off_events,
                           uint32_t rx_dropped, can_health_t *out);

#endif
