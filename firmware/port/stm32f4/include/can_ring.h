/* SPDX-License-Identifier: MIT */
/*
 * can_ring.h - single-producer single-consumer lock-free ring of CAN frames.
 *
 * RX: the bxCAN FIFO0 interrupt produces, the main loop consumes (the core
 * must never see a frame from an interrupt that can preempt robot_tick(),
 * see hal.h). TX: the main loop (the core's can_send) produces, the CAN TX
 * interrupt consumes into the three hardware mailboxes.
 *
 * head and tail are free-running uint32_t counters; head is written only by
 * the producer and tail only by the consumer, so no lock and no interrupt
 * masking is needed. count = head - tail (mod 2^32) <= CAN_RING_CAPACITY.
 * A frame is fully written to its slot before head is advanced (barrier), so
 * the consumer never reads a half-written frame.
 */
#ifndef SWIPENAV_CAN_RING_H
#define SWIPENAV_CAN_RING_H

#include <stdbool.h>
#include <stdint.h>

#include "hal.h"

#define CAN_RING_CAPACITY 32u /* power of two: index = counter & (capacity - 1) */

typedef struct {
    volatile uint32_t head;  /* frames pushed so far (producer) */
    volatile uint32_t tail;  /* frames popped so far (consumer) */
    volatile uint32_t dropped; /* pushes refused because full (producer) */
    can_frame_t slot[CAN_RING_CAPACITY];
} can_ring_t;

void can_ring_init(can_ring_t *ring);
/* Producer side. false (and dropped + 1) when the ring is full. */
bool can_ring_push(can_ring_t *ring, const can_frame_t *frame);
/* Consumer side. false when empty (out untouched). */
bool can_ring_pop(can_ring_t *ring, can_frame_t *out);
/* Consumer side: look at the oldest frame without removing it. */
bool can_ring_peek(const can_ring_t *ring, can_frame_t *out);
uint32_t can_ring_count(const can_ring_t *ring);

#endif
