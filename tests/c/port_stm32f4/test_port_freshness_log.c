/* SPDX-License-Identifier: MIT */
/* test_port_freshness_log.c - the freshness reservation's flash log
 * (firmware/port/stm32f4/src/freshness_log.c) on a RAM model of the flash:
 * programming only clears bits, erasing sets every bit, controller errors
 * and power cuts are injected. A cut stops the machine inside one program
 * or erase, which is then left torn: none, all or a random part of its bits
 * changed, or bits left weak (read one way now and the other way after the
 * cells settle, at a later boot). The property, at every cut position in a
 * workload of boots and stores that fills and switches sectors: after any
 * reset, load returns a value >= every value whose store returned true, and
 * never one that was not stored. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "freshness_log.h"

#define MODEL_MAX_SLOTS 16384u /* the real sector: 128 KiB / 8 B */
#define MODEL_WORDS (2u * MODEL_MAX_SLOTS)

/* How a cut operation leaves its bits: unchanged, all changed, a random
 * part; WEAK_ZERO / WEAK_BLANK: changed in the end but a part / all of them
 * still read unchanged (a torn record that reads blank now); WEAK_ONE: a
 * part reads changed now but is not in the end (a torn record that reads
 * complete now and fails later); MIXED: all of it at random. */
enum { TEAR_NONE, TEAR_ALL, TEAR_RANDOM, TEAR_WEAK_ZERO, TEAR_WEAK_BLANK, TEAR_WEAK_ONE, TEAR_MIXED, TEAR_MODES };

typedef struct {
    /* settled contents; a weak bit reads the other way until settle() */
    uint32_t mem[2][MODEL_WORDS];
    uint32_t fade0[2][MODEL_WORDS]; /* read 1 now, 0 once settled (mem has 0) */
    uint32_t fade1[2][MODEL_WORDS]; /* read 0 now, 1 once settled (mem has 1) */
    uint32_t words;
    long ops;        /* programs + erases so far */
    long cut_at;     /* the op the power is cut in (-1: never) */
    int tear;
    bool dead;
    uint64_t rng;
    long erases, programs;
    long fail_program_at, fail_erase_at; /* controller error on that op (-1: none) */
    long erase_leaves_at; /* an erase that reports success but leaves a word programmed */
    long program_lies_at; /* a program that reports success but writes nothing */
} model_t;

static model_t model;

static uint32_t rnd(model_t *m)
{
    m->rng ^= m->rng << 13;
    m->rng ^= m->rng >> 7;
    m->rng ^= m->rng << 17;
    return (uint32_t)(m->rng >> 11);
}

static uint32_t m_read(void *ctx, uint32_t sector, uint32_t word)
{
    model_t *m = ctx;
    assert_true(sector < 2u && word < m->words);
    return (m->mem[sector][word] | m->fade0[sector][word]) & ~m->fade1[sector][word];
}

/* The bits of mask that the tear mode changes (the rest stay as they were). */
static uint32_t torn_part(model_t *m, uint32_t mask, uint32_t *weak0, uint32_t *weak1)
{
    *weak0 = *weak1 = 0u;
    switch (m->tear) {
    case TEAR_NONE: return 0u;
    case TEAR_ALL: return mask;
    case TEAR_RANDOM: return mask & rnd(m);
    case TEAR_WEAK_ZERO: *weak0 = mask & rnd(m); return mask;
    case TEAR_WEAK_BLANK: *weak0 = mask; return mask;
    case TEAR_WEAK_ONE: *weak1 = mask & rnd(m); return mask;
    default: {
        const uint32_t part = mask & rnd(m);
        *weak0 = part & rnd(m);
        *weak1 = part & ~*weak0 & rnd(m);
        return part;
    }
    }
}

static bool m_program(void *ctx, uint32_t sector, uint32_t word, uint32_t value)
{
    model_t *m = ctx;
    assert_true(sector < 2u && word < m->words);
    if (m->dead) {
        return false;
    }
    const long op = m->ops++;
    m->programs++;
    if (op == m->fail_program_at) {
        return false; /* e.g. PGSERR: nothing written */
    }
    if (op == m->program_lies_at) {
        return true;
    }
    uint32_t *w = &m->mem[sector][word];
    if (op == m->cut_at) {
        m->dead = true;
        const uint32_t clear = ~value & m_read(m, sector, word);
        uint32_t weak0, weak1;
        const uint32_t part = torn_part(m, clear, &weak0, &weak1);
        /* weak0: programmed in the end but reads 1 now; weak1: reads 0 now, 1 in the end */
        *w &= ~(part & ~weak1);
        m->fade0[sector][word] |= weak0;
        m->fade0[sector][word] &= ~weak1;
        m->fade1[sector][word] |= weak1 & *w;
        return false;
    }
    *w &= value;
    m->fade0[sector][word] &= value; /* programmed again: solid */
    m->fade1[sector][word] &= value;
    m->fade1[sector][word] &= *w;
    return true;
}

static bool m_erase(void *ctx, uint32_t sector)
{
    model_t *m = ctx;
    assert_true(sector < 2u);
    if (m->dead) {
        return false;
    }
    const long op = m->ops++;
    m->erases++;
    if (op == m->fail_erase_at) {
        return false;
    }
    if (op == m->erase_leaves_at) {
        for (uint32_t i = 0u; i < m->words; i++) {
            m->mem[sector][i] = FRESHLOG_BLANK;
        }
        m->mem[sector][m->words - 3u] = 0x12345678u;
        return true;
    }
    if (op == m->cut_at) {
        m->dead = true;
        for (uint32_t i = 0u; i < m->words; i++) {
            uint32_t weak0, weak1;
            const uint32_t set = torn_part(m, ~m_read(m, sector, i), &weak0, &weak1);
            /* weak0: reads erased now, back to 0 once settled (the erase did
             * not take); weak1: erased in the end, reads 0 now */
            m->fade0[sector][i] &= ~set;
            m->fade1[sector][i] &= ~set;
            m->mem[sector][i] |= set & ~weak0;
            m->fade0[sector][i] |= set & weak0 & ~m->mem[sector][i];
            m->fade1[sector][i] |= weak1 & ~weak0 & m->mem[sector][i];
        }
        return false;
    }
    for (uint32_t i = 0u; i < m->words; i++) {
        m->mem[sector][i] = FRESHLOG_BLANK;
        m->fade0[sector][i] = m->fade1[sector][i] = 0u;
    }
    return true;
}

static const freshlog_flash_t flash = {&model, m_read, m_program, m_erase};

/* What an older image may leave in the sectors: code with valid-looking
 * {v, ~v} pairs of values never stored. */
static void fill_with_old_code(void)
{
    for (uint32_t s = 0u; s < 2u; s++) {
        for (uint32_t i = 0u; i < model.words; i += 2u) {
            model.mem[s][i] = 0xF0000000u + i;
            model.mem[s][i + 1u] = (i % 4u == 0u) ? ~(0xF0000000u + i) : 0x4770BF00u;
        }
    }
}

static void model_init(uint32_t slots, uint64_t seed)
{
    memset(&model, 0, sizeof model);
    model.words = 2u * slots;
    for (uint32_t s = 0u; s < 2u; s++) {
        for (uint32_t i = 0u; i < model.words; i++) {
            model.mem[s][i] = FRESHLOG_BLANK;
        }
    }
    model.cut_at = model.fail_program_at = model.fail_erase_at = model.erase_leaves_at = model.program_lies_at = -1;
    model.rng = seed | 1u;
}

static void settle(void)
{
    for (uint32_t s = 0u; s < 2u; s++) {
        for (uint32_t i = 0u; i < model.words; i++) {
            model.fade0[s][i] = model.fade1[s][i] = 0u;
        }
    }
}

/* ------------------------------------------------------------ plain use */
static void test_a_blank_flash_is_formatted_and_holds_the_last_value(void **state)
{
    (void)state;
    model_init(16u, 1u);
    freshlog_t log;
    assert_true(freshlog_mount(&log, &flash, 16u));
    assert_true(log.formatted);
    assert_int_equal(log.erased, 2);
    uint32_t v = 7u;
    assert_false(freshlog_load(&log, &v));
    assert_int_equal(v, 7u);
    for (uint32_t i = 1u; i <= 5u; i++) {
        assert_true(freshlog_store(&log, i * 1024u));
    }
    assert_true(freshlog_load(&log, &v));
    assert_int_equal(v, 5u * 1024u);
    assert_true(freshlog_mount(&log, &flash, 16u)); /* reset */
    assert_false(log.formatted);
    assert_int_equal(log.erased, 0); /* the spare was clean: no erase at this boot */
    assert_true(freshlog_load(&log, &v));
    assert_int_equal(v, 5u * 1024u);
}

static void test_what_an_older_image_left_in_the_sectors_is_never_read_as_a_value(void **state)
{
    (void)state;
    model_init(16u, 2u);
    fill_with_old_code();
    freshlog_t log;
    assert_true(freshlog_mount(&log, &flash, 16u));
    assert_true(log.formatted);
    uint32_t v;
    assert_false(freshlog_load(&log, &v));
    assert_true(freshlog_store(&log, 2048u));
    assert_true(freshlog_mount(&log, &flash, 16u));
    assert_true(freshlog_load(&log, &v));
    assert_int_equal(v, 2048u);
}

static void test_a_value_not_above_the_stored_one_writes_nothing(void **state)
{
    (void)state;
    model_init(16u, 3u);
    freshlog_t log;
    assert_true(freshlog_mount(&log, &flash, 16u));
    assert_true(freshlog_store(&log, 5000u));
    const long programs = model.programs;
    assert_true(freshlog_store(&log, 5000u));
    assert_true(freshlog_store(&log, 10u));
    assert_int_equal(model.programs, programs);
    uint32_t v;
    assert_true(freshlog_load(&log, &v));
    assert_int_equal(v, 5000u);
}

static void test_stores_never_erase_and_switch_sectors_without_an_erase(void **state)
{
    (void)state;
    model_init(16u, 4u);
    freshlog_t log;
    assert_true(freshlog_mount(&log, &flash, 16u));
    const long erases = model.erases;
    /* format: both sectors prepared, 15 record slots each */
    assert_int_equal(freshlog_capacity(&log), 30u);
    uint32_t value = 0u;
    for (unsigned i = 0u; i < 30u; i++) {
        value += 1024u;
        assert_true(freshlog_store(&log, value));
    }
    assert_int_equal(model.erases, erases);
    assert_int_equal(log.active, 1u);
    assert_int_equal(freshlog_capacity(&log), 0u);
    assert_false(freshlog_store(&log, value + 1024u)); /* both full until a boot */
    uint32_t v;
    assert_true(freshlog_load(&log, &v));
    assert_int_equal(v, value);
    /* the next boot erases the full old sector (after a fresh copy) */
    assert_true(freshlog_mount(&log, &flash, 16u));
    assert_int_equal(log.erased, 1);
    assert_true(freshlog_load(&log, &v));
    assert_int_equal(v, value);
    assert_true(freshlog_capacity(&log) > 0u);
    assert_true(freshlog_store(&log, value + 1024u));
}

static void test_a_controller_error_fails_that_store_and_the_next_uses_a_new_slot(void **state)
{
    (void)state;
    model_init(16u, 5u);
    freshlog_t log;
    assert_true(freshlog_mount(&log, &flash, 16u));
    assert_true(freshlog_store(&log, 1024u));
    model.fail_program_at = model.ops + 1; /* the check word of the next record */
    assert_false(freshlog_store(&log, 2048u));
    assert_true(freshlog_store(&log, 3072u));
    assert_true(freshlog_mount(&log, &flash, 16u));
    uint32_t v;
    assert_true(freshlog_load(&log, &v));
    assert_int_equal(v, 3072u);
}

static void test_a_record_that_does_not_read_back_fails_its_store(void **state)
{
    (void)state;
    model_init(16u, 10u);
    freshlog_t log;
    assert_true(freshlog_mount(&log, &flash, 16u));
    assert_true(freshlog_store(&log, 1024u));
    model.program_lies_at = model.ops; /* the value word of the next record */
    assert_false(freshlog_store(&log, 2048u));
    uint32_t v;
    assert_true(freshlog_load(&log, &v));
    assert_int_equal(v, 1024u);
}

static void test_a_failed_erase_at_boot_keeps_the_value_and_the_active_sector(void **state)
{
    (void)state;
    model_init(16u, 6u);
    freshlog_t log;
    assert_true(freshlog_mount(&log, &flash, 16u));
    uint32_t value = 0u;
    for (unsigned i = 0u; i < 17u; i++) { /* into the second sector */
        value += 1024u;
        assert_true(freshlog_store(&log, value));
    }
    /* boot: the copy of the value is written, then the erase fails */
    model.fail_erase_at = model.ops + 4; /* after the fence and the copy, two words each */
    assert_true(freshlog_mount(&log, &flash, 16u));
    assert_true(log.spare_failed);
    uint32_t v;
    assert_true(freshlog_load(&log, &v));
    assert_int_equal(v, value);
    assert_true(freshlog_store(&log, value + 1024u));
    assert_true(freshlog_mount(&log, &flash, 16u)); /* the next boot tries again */
    assert_false(log.spare_failed);
    assert_true(freshlog_load(&log, &v));
    assert_int_equal(v, value + 1024u);
}

static void test_an_unwritable_flash_fails_every_store_but_never_invents_a_value(void **state)
{
    (void)state;
    model_init(16u, 7u);
    model.fail_erase_at = 0; /* the format's first erase */
    freshlog_t log;
    assert_false(freshlog_mount(&log, &flash, 16u));
    uint32_t v;
    assert_false(freshlog_load(&log, &v));
    assert_false(freshlog_store(&log, 1024u));
    assert_false(freshlog_mount(&log, &flash, 2u)); /* too small */
    assert_false(freshlog_mount(&log, NULL, 16u));
}

static void test_the_real_sector_size_gives_16383_stores_per_sector(void **state)
{
    (void)state;
    model_init(MODEL_MAX_SLOTS, 8u);
    freshlog_t log;
    assert_true(freshlog_mount(&log, &flash, MODEL_MAX_SLOTS));
    assert_int_equal(freshlog_capacity(&log), 2u * (MODEL_MAX_SLOTS - 1u));
    assert_true(freshlog_store(&log, 1024u));
    /* later boots skip one slot each (a blank-looking slot may be torn) */
    assert_true(freshlog_mount(&log, &flash, MODEL_MAX_SLOTS));
    assert_int_equal(freshlog_capacity(&log), (MODEL_MAX_SLOTS - 3u) + (MODEL_MAX_SLOTS - 2u));
    uint32_t v;
    assert_true(freshlog_load(&log, &v));
    assert_int_equal(v, 1024u);
}

/* ------------------------------------------------------------ power cuts */
/* Stores per boot: sectors of 8 slots (6 records after header and skip)
 * fill and switch inside a boot, and the 14-store boot runs both full. */
static const unsigned workload[] = {0u, 3u, 9u, 1u, 14u, 5u, 0u, 7u, 2u, 6u};
#define CUT_SLOTS 8u

typedef struct {
    bool acked_any;
    uint32_t acked;     /* the largest value whose store returned true */
    uint32_t attempted; /* the largest value ever passed to store */
    uint32_t value;
    unsigned stores_true, mounts;
} run_t;

static void check_load(const freshlog_t *log, const run_t *r, const char *when, long cut, int tear)
{
    uint32_t v = 0u;
    const bool have = freshlog_load(log, &v);
    if ((r->acked_any && (!have || v < r->acked)) || (have && v > r->attempted)) {
        fail_msg("cut at op %ld tear %d, %s: load %s %u, acked %u (any %d), attempted %u", cut, tear, when,
                 have ? "=" : "none", (unsigned)v, (unsigned)r->acked, (int)r->acked_any, (unsigned)r->attempted);
    }
}

static void do_stores(freshlog_t *log, run_t *r, unsigned n)
{
    for (unsigned i = 0u; i < n && !model.dead; i++) {
        r->value += 1024u;
        r->attempted = r->value;
        const long erases = model.erases;
        const bool ok = freshlog_store(log, r->value);
        assert_int_equal(model.erases, erases); /* never an erase in the loop */
        if (ok && !model.dead) {
            r->acked_any = true;
            r->acked = r->value;
            r->stores_true++;
        }
    }
}

/* The workload with a cut at op `cut` (-1: none), from blank or old-code
 * sectors; then power comes back: a boot with the weak bits unsettled,
 * `stores_unsettled` stores (0 or 1), the cells settle, two more boots with
 * stores between them. load is checked at every boot and after the stores. */
static long run_with_cut(long cut, int tear, uint64_t seed, bool old_code, unsigned stores_unsettled, run_t *r)
{
    model_init(CUT_SLOTS, seed);
    if (old_code) {
        fill_with_old_code();
    }
    model.cut_at = cut;
    model.tear = tear;
    *r = (run_t){0};
    r->value = 100u;
    freshlog_t log;
    for (size_t b = 0u; b < sizeof workload / sizeof workload[0] && !model.dead; b++) {
        (void)freshlog_mount(&log, &flash, CUT_SLOTS);
        r->mounts++;
        if (model.dead) {
            break;
        }
        check_load(&log, r, "boot", cut, tear);
        do_stores(&log, r, workload[b]);
    }
    const long ops = model.ops;
    model.dead = false;
    model.cut_at = -1;
    (void)freshlog_mount(&log, &flash, CUT_SLOTS);
    check_load(&log, r, "first boot after the cut", cut, tear);
    do_stores(&log, r, stores_unsettled);
    settle(); /* weak bits now read the other way */
    for (int round = 0; round < 2; round++) {
        (void)freshlog_mount(&log, &flash, CUT_SLOTS);
        check_load(&log, r, "boot after the cells settled", cut, tear);
        do_stores(&log, r, 4u);
        check_load(&log, r, "after stores", cut, tear);
    }
    /* the store works again after the cut and a boot or two */
    assert_true(r->acked_any);
    assert_int_equal(r->acked, r->value);
    return ops;
}

static void test_after_a_power_cut_at_any_step_load_is_at_least_every_acknowledged_value(void **state)
{
    (void)state;
    run_t r;
    const long total = run_with_cut(-1, TEAR_NONE, 1u, true, 0u, &r);
    assert_true(total > 100);
    assert_true(r.stores_true > 30u); /* the workload fills and switches sectors */
    unsigned runs = 0u;
    for (int tear = 0; tear < TEAR_MODES; tear++) {
        for (uint64_t seed = 1u; seed <= 4u; seed++) {
            for (long cut = 0; cut <= total + 2; cut++) {
                (void)run_with_cut(cut, tear, seed * 7919u + (uint64_t)cut, (seed & 1u) != 0u,
                                   (unsigned)(seed >> 1) & 1u, &r);
                runs++;
            }
        }
    }
    printf("freshness log: %u power-cut runs, cut at each of the %ld flash operations, every one held\n", runs,
           total);
}

static void test_an_erase_that_reports_success_but_left_bits_is_not_trusted(void **state)
{
    (void)state;
    model_init(16u, 9u);
    model.erase_leaves_at = 1; /* the format's second erase */
    freshlog_t log;
    assert_false(freshlog_mount(&log, &flash, 16u));
    model.erase_leaves_at = -1;
    assert_true(freshlog_mount(&log, &flash, 16u));
    assert_true(freshlog_store(&log, 1024u));
    for (uint32_t i = 0u; i < 16u; i++) {
        assert_true(freshlog_store(&log, 2048u + 1024u * i)); /* into the second sector */
    }
    model.erase_leaves_at = model.ops + 4; /* the boot's erase of the first sector, after fence and copy */
    assert_true(freshlog_mount(&log, &flash, 16u));
    assert_true(log.spare_failed);
    uint32_t v;
    assert_true(freshlog_load(&log, &v));
    assert_int_equal(v, 2048u + 1024u * 15u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_a_blank_flash_is_formatted_and_holds_the_last_value),
        cmocka_unit_test(test_what_an_older_image_left_in_the_sectors_is_never_read_as_a_value),
        cmocka_unit_test(test_a_value_not_above_the_stored_one_writes_nothing),
        cmocka_unit_test(test_stores_never_erase_and_switch_sectors_without_an_erase),
        cmocka_unit_test(test_a_controller_error_fails_that_store_and_the_next_uses_a_new_slot),
        cmocka_unit_test(test_a_record_that_does_not_read_back_fails_its_store),
        cmocka_unit_test(test_a_failed_erase_at_boot_keeps_the_value_and_the_active_sector),
        cmocka_unit_test(test_an_unwritable_flash_fails_every_store_but_never_invents_a_value),
        cmocka_unit_test(test_the_real_sector_size_gives_16383_stores_per_sector),
        cmocka_unit_test(test_an_erase_that_reports_success_but_left_bits_is_not_trusted),
        cmocka_unit_test(test_after_a_power_cut_at_any_step_load_is_at_least_every_acknowledged_value),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
