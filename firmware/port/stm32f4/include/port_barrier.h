/* SPDX-License-Identifier: MIT */
/*
 * port_barrier.h - the memory barrier of the lock-free rings. On the
 * Cortex-M4 (single core) an interrupt and the main loop share the rings: a
 * compiler barrier orders the slot write before the index store, and DMB
 * makes that order hold for any bus master too (ARM application note 321,
 * "memory barriers"). Natively (unit tests on x86-64, total store order) the
 * compiler barrier is enough.
 */
#ifndef SWIPENAV_PORT_BARRIER_H
#define SWIPENAV_PORT_BARRIER_H

#if defined(__arm__)
#define PORT_MEMORY_BARRIER() __asm__ volatile("dmb 0xF" ::: "memory")
#else
#define PORT_MEMORY_BARRIER() __asm__ volatile("" ::: "memory")
#endif

#endif
