/* SPDX-License-Identifier: MIT */
/* can_ring.c - SPSC lock-free frame ring, see can_ring.h. Pure logic: no
 * register access, unit-tested natively (tests/c/port_stm32f4). */
#include "can_ring.h"

#include "port_barrier.h"

#define RING_MASK (CAN_RING_CAPACITY - 1u)

#if (CAN_RING_CAPACITY & RING_MASK) != 0u
#error "CAN_RING_CAPACITY must be a power of two"
#endif

void can_ring_init(can_ring_t *ring)
{
    ring->head = 0u;
    ring->tail = 0u;
    ring->dropped = 0u;
}

bool can_ring_push(can_ring_t *ring, const can_frame_t *frame)
{
    const uint32_t head = ring->head;
    const uint32_t tail = ring->tail; /* consumer's index, read once */
    if ((uint32_t)(head - tail) >= CAN_RING_CAPACITY) {
        ring->dropped = ring->dropped + 1u;
        return false;
    }
    ring->slot[head & RING_MASK] = *frame;
    PORT_MEMORY_BARRIER(); /* slot complete before it is published */
    ring->head = head + 1u;
    return true;
}

bool can_ring_peek(const can_ring_t *ring, can_frame_t *out)
{
    const uint32_t tail = ring->tail;
    const uint32_t head = ring->head; /* producer's index, read once */
    if (head == tail) {
        return false;
    }
    PORT_MEMORY_BARRIER(); /* read the slot only after seeing head */
    *out = ring->slot[tail & RING_MASK];
    return true;
}

bool can_ring_pop(can_ring_t *ring, can_frame_t *out)
{
    if (!can_ring_peek(ring, out)) {
        return false;
    }
    PORT_MEMORY_BARRIER(); /* slot copied before it is handed back */
    ring->tail = ring->tail + 1u;
    return true;
}

uint32_t can_ring_count(const can_ring_t *ring)
{
    const uint32_t tail = ring->tail;
    return (uint32_t)(ring->head - tail);
}
