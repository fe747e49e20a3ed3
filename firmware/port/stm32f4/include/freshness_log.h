/* SPDX-License-Identifier: MIT */
/*
 * freshness_log.h - the persistent store of the freshness reservation
 * (docs/security.md "Freshness across resets") as a log of 8-byte records in
 * two flash sectors. Chip-independent: the flash is reached through
 * freshlog_flash_t (hw_flash.c on the STM32F4, a RAM model with injected
 * power cuts in tests/c/port_stm32f4/test_port_freshness_log.c).
 *
 * Layout of each sector, in 8-byte slots of two 32-bit words:
 *   slot 0       header {FRESHLOG_HEADER_W0, FRESHLOG_HEADER_W1}, written
 *                after the sector was erased and checked blank
 *   slot 1..N-1  records {value, ~value}, appended in order; a slot of two
 *                0xFFFFFFFF words is blank
 * Flash programming only clears bits and erasing sets them all, so a record
 * cut off by a power loss (either word partly programmed) fails
 * value == ~check, and so does a blank slot. A half-erased record can only
 * gain 1 bits, which cannot turn {v, ~v} into another valid pair {v', ~v'}
 * (v' >= v and ~v' >= ~v bitwise force v' = v): an interrupted erase never
 * makes up a value.
 *
 * The stored value is the largest valid record of both sectors (the core
 * only ever stores a larger reservation). Guarantee, tested at every power
 * cut: after any reset, load returns a value >= every value whose store
 * returned true.
 *
 * Erasing a sector takes up to seconds and stalls the CPU (it executes from
 * the same flash bank), so only freshlog_mount() erases, at boot before the
 * 1 ms loop; freshlog_store() only programs two words:
 *   - mount: the sector with the largest value is active; the other (the
 *     spare) is erased and given a header unless it has a header and no
 *     record. Before erasing it, the largest value is written once
 *     more into the active sector by this mount, so the copy that survives
 *     is a completed write, never only the record a power cut interrupted.
 *   - store: appends to the active sector; when it is full, the record goes
 *     to the prepared spare, which becomes active (the new sector's first
 *     record exists before the old one is erased: at the next mount). It
 *     programs two words (four for the first record after a boot: the
 *     fence below).
 *   - both full within one boot (2 x (slots - 2) stores without a reset):
 *     store returns false until the next boot erases the old sector.
 * A slot that reads blank may still hold the start of a write that a
 * power cut stopped (cells that read 1 now and 0 later), and only ever the
 * first blank-looking slot of a sector: before the first record after a
 * mount, that slot is fenced with {0, 0} (every bit cleared for good) and
 * the record goes into the next one.
 */
#ifndef SWIPENAV_FRESHNESS_LOG_H
#define SWIPENAV_FRESHNESS_LOG_H

#include <stdbool.h>
#include <stdint.h>

#define FRESHLOG_SECTORS 2u
#define FRESHLOG_BLANK 0xFFFFFFFFu
/* "SWNF" (swipenav freshness), format 1. W1 != ~W0: a header is never a record. */
#define FRESHLOG_HEADER_W0 0x464E5753u
#define FRESHLOG_HEADER_W1 0x00000001u
#define FRESHLOG_FENCE 0x00000000u /* {0, 0}: a fenced slot (0 != ~0: never a record) */
#define FRESHLOG_MIN_SLOTS 4u

/* The flash under the log. word: index of a 32-bit word inside the sector.
 * program: clears the bits that are 0 in value (flash cannot set a bit);
 * false on a controller error. erase: every bit of the sector to 1; false on
 * an error. Both return only when the operation is over. */
typedef struct {
    void *ctx;
    uint32_t (*read)(void *ctx, uint32_t sector, uint32_t word);
    bool (*program)(void *ctx, uint32_t sector, uint32_t word, uint32_t value);
    bool (*erase)(void *ctx, uint32_t sector);
} freshlog_flash_t;

typedef struct {
    const freshlog_flash_t *flash;
    uint32_t slots;       /* 8-byte slots per sector */
    uint32_t active;      /* the sector appended to */
    uint32_t next;        /* next slot of the active sector to program */
    bool fence;           /* fence `next` before the first record there */
    uint32_t spare_next;  /* first slot of the spare for the switch; 0: none ready */
    bool spare_fence;
    uint32_t value;       /* the largest value stored (valid when has_value) */
    bool has_value;
    bool mounted;         /* stores can be attempted (load works without) */
    /* what the mount did, for the boot log */
    bool formatted;       /* no header anywhere: both sectors erased */
    uint8_t erased;       /* sectors erased */
    bool spare_failed;    /* the spare could not be prepared (erase or header failed) */
} freshlog_t;

/* Boot only (may erase: seconds): read both sectors, pick the active one,
 * prepare the spare. slots: 8-byte slots per sector (>= FRESHLOG_MIN_SLOTS).
 * false when the store cannot be written (every store then returns false;
 * load still returns what was read). */
bool freshlog_mount(freshlog_t *log, const freshlog_flash_t *flash, uint32_t slots);

/* The largest stored value; false when nothing valid is stored. */
bool freshlog_load(const freshlog_t *log, uint32_t *value);

/* Persist value (two word programs, verified; never erases). A value not
 * above the stored one is already covered: true without writing. false when
 * it could not be written; the next call tries the next slot. */
bool freshlog_store(freshlog_t *log, uint32_t value);

/* Stores left before store returns false (for the boot log). */
uint32_t freshlog_capacity(const freshlog_t *log);

#endif
