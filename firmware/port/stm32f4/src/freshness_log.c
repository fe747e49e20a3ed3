/* SPDX-License-Identifier: MIT */
/*
 * freshness_log.c - the freshness reservation's record log in two flash
 * sectors (freshness_log.h has the layout and the power-cut argument).
 */
#include "freshness_log.h"

#include <stddef.h>

typedef struct {
    bool header;     /* slot 0 is an intact header */
    uint32_t used;   /* last non-blank slot + 1 (0: the sector reads blank) */
    bool has_value;
    uint32_t value;  /* the largest valid record */
} freshlog_scan_t;

static uint32_t rd(const freshlog_t *log, uint32_t sector, uint32_t word)
{
    return log->flash->read(log->flash->ctx, sector, word);
}

static void scan(const freshlog_t *log, uint32_t sector, freshlog_scan_t *out)
{
    out->header = rd(log, sector, 0u) == FRESHLOG_HEADER_W0 && rd(log, sector, 1u) == FRESHLOG_HEADER_W1;
    out->used = 0u;
    out->has_value = false;
    out->value = 0u;
    for (uint32_t slot = 0u; slot < log->slots; slot++) {
        const uint32_t v = rd(log, sector, 2u * slot);
        const uint32_t c = rd(log, sector, 2u * slot + 1u);
        if (v != FRESHLOG_BLANK || c != FRESHLOG_BLANK) {
            out->used = slot + 1u;
        }
        /* slot 0 is the header's: never a record */
        if (slot > 0u && c == ~v && (!out->has_value || v > out->value)) {
            out->has_value = true;
            out->value = v;
        }
    }
}

/* Program one slot, first word first, and read both back. */
static bool program_slot(const freshlog_t *log, uint32_t sector, uint32_t slot, uint32_t w0, uint32_t w1)
{
    const freshlog_flash_t *f = log->flash;
    if (!f->program(f->ctx, sector, 2u * slot, w0) || !f->program(f->ctx, sector, 2u * slot + 1u, w1)) {
        return false;
    }
    return rd(log, sector, 2u * slot) == w0 && rd(log, sector, 2u * slot + 1u) == w1;
}

/* Erase, check every word blank (an erase that reports success but left
 * bits is not trusted), then write the header. */
static bool prepare(freshlog_t *log, uint32_t sector)
{
    log->erased++;
    if (!log->flash->erase(log->flash->ctx, sector)) {
        return false;
    }
    for (uint32_t w = 0u; w < 2u * log->slots; w++) {
        if (rd(log, sector, w) != FRESHLOG_BLANK) {
            return false;
        }
    }
    return true;
}

static bool write_header(const freshlog_t *log, uint32_t sector)
{
    return program_slot(log, sector, 0u, FRESHLOG_HEADER_W0, FRESHLOG_HEADER_W1);
}

/* The next slot of a sector that a mount did not erase: the first slot
 * after the last non-blank one may hold a write a power cut stopped with
 * bits that read blank now and programmed later. It is fenced, {0, 0}
 * programmed over it (every bit cleared for good; never a record), before
 * the first record goes into the slot after it. Lazily, at that record: a
 * boot that stores nothing costs no slot. */
static uint32_t take_slot(freshlog_t *log, uint32_t sector, uint32_t *next, bool *fence)
{
    if (*fence) {
        *fence = false;
        if (*next < log->slots) {
            /* a failed fence is not retried: the slot after it was never touched */
            (void)program_slot(log, sector, *next, FRESHLOG_FENCE, FRESHLOG_FENCE);
            (*next)++;
        }
    }
    return (*next)++;
}

bool freshlog_mount(freshlog_t *log, const freshlog_flash_t *flash, uint32_t slots)
{
    *log = (freshlog_t){0};
    log->flash = flash;
    log->slots = slots;
    if (flash == NULL || slots < FRESHLOG_MIN_SLOTS || slots > 0x7FFFFFFFu) {
        return false;
    }
    freshlog_scan_t sc[FRESHLOG_SECTORS];
    scan(log, 0u, &sc[0]);
    scan(log, 1u, &sc[1]);

    if (!sc[0].header && !sc[1].header) {
        /* Never formatted (a new chip, or whatever an older image left in
         * these sectors): its contents are not ours. Both are erased before
         * either gets a header, so a cut in between formats again. */
        log->formatted = true;
        if (!prepare(log, 0u) || !prepare(log, 1u) || !write_header(log, 0u) || !write_header(log, 1u)) {
            return false;
        }
        log->active = 0u;
        log->next = 1u;
        log->spare_next = 1u;
        log->mounted = true;
        return true;
    }

    /* Records count in both sectors, headers or not (a header's bits may
     * fade; a record never needs one): the largest value wins. */
    if (sc[0].has_value || sc[1].has_value) {
        log->active = (sc[1].has_value && (!sc[0].has_value || sc[1].value > sc[0].value)) ? 1u : 0u;
        log->has_value = true;
        log->value = sc[log->active].value;
    } else {
        log->active = sc[0].header ? 0u : 1u;
    }
    const uint32_t spare = 1u - log->active;
    log->next = sc[log->active].used > 0u ? sc[log->active].used : 1u;
    log->fence = true;
    log->mounted = true;

    if (sc[spare].header && !sc[spare].has_value && sc[spare].used <= log->slots / 2u) {
        /* no record in it: ready for the switch as it is */
        log->spare_next = sc[spare].used;
        log->spare_fence = true;
        return true;
    }

    /* The spare holds old records (or no header, or mostly junk): erase
     * it. First the largest value gets a copy written by this mount, so the
     * copy that survives the erase is a completed write. */
    if (log->has_value && log->next + 1u < log->slots) {
        const uint32_t slot = take_slot(log, log->active, &log->next, &log->fence);
        if (!program_slot(log, log->active, slot, log->value, ~log->value)) {
            log->spare_failed = true; /* the spare stays as it is; the active sector has room */
            return true;
        }
    }
    if (!prepare(log, spare) || !write_header(log, spare)) {
        log->spare_failed = true; /* stores go on in the active sector while it has room */
        log->spare_next = 0u;
        return true;
    }
    log->spare_next = 1u;
    log->spare_fence = false; /* erased by this mount: nothing torn in it */
    if (log->has_value && log->next + 1u >= log->slots) {
        /* The active sector is full: the value moves into the fresh spare
         * now; the full one is erased at the next mount. */
        if (!program_slot(log, spare, 1u, log->value, ~log->value)) {
            log->spare_next = 2u;
            return true;
        }
        log->active = spare;
        log->next = 2u;
        log->fence = false;
        log->spare_next = 0u;
    }
    return true;
}

bool freshlog_load(const freshlog_t *log, uint32_t *value)
{
    if (!log->has_value) {
        return false; /* readable even where the store is not writable */
    }
    *value = log->value;
    return true;
}

/* Room for a record in a sector from next on (with its fence). */
static bool room(const freshlog_t *log, uint32_t next, bool fence)
{
    return next != 0u && next + (fence ? 1u : 0u) < log->slots;
}

bool freshlog_store(freshlog_t *log, uint32_t value)
{
    if (!log->mounted) {
        return false;
    }
    if (log->has_value && value <= log->value) {
        return true; /* the stored reservation already covers it */
    }
    if (room(log, log->next, log->fence)) {
        const uint32_t slot = take_slot(log, log->active, &log->next, &log->fence); /* never reused */
        if (!program_slot(log, log->active, slot, value, ~value)) {
            return false;
        }
    } else if (room(log, log->spare_next, log->spare_fence)) {
        /* switch: the spare's first record; the full sector keeps its
         * records until the next mount has erased it */
        const uint32_t spare = 1u - log->active;
        const uint32_t slot = take_slot(log, spare, &log->spare_next, &log->spare_fence);
        if (!program_slot(log, spare, slot, value, ~value)) {
            return false;
        }
        log->active = spare;
        log->next = log->spare_next;
        log->fence = false;
        log->spare_next = 0u;
    } else {
        return false; /* both sectors full until the next boot */
    }
    log->value = value;
    log->has_value = true;
    return true;
}

uint32_t freshlog_capacity(const freshlog_t *log)
{
    if (!log->mounted) {
        return 0u;
    }
    uint32_t n = 0u;
    if (room(log, log->next, log->fence)) {
        n += log->slots - log->next - (log->fence ? 1u : 0u);
    }
    if (room(log, log->spare_next, log->spare_fence)) {
        n += log->slots - log->spare_next - (log->spare_fence ? 1u : 0u);
    }
    return n;
}
