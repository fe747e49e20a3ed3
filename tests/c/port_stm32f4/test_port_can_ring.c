/* SPDX-License-Identifier: MIT */
/* test_port_can_ring.c - the SPSC frame ring between the CAN interrupts and
 * the main loop (firmware/port/stm32f4/src/can_ring.c). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <pthread.h>
#include <stdint.h>
#include <string.h>

#include "can_ring.h"

static can_frame_t frame_n(uint32_t n)
{
    can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = (uint16_t)(n & 0x7FFu);
    f.dlc = 8u;
    for (int i = 0; i < 4; i++) {
        f.data[i] = (uint8_t)(n >> (8 * i));
    }
    f.data[7] = 0xA5u;
    return f;
}

static uint32_t n_of(const can_frame_t *f)
{
    return (uint32_t)f->data[0] | ((uint32_t)f->data[1] << 8) | ((uint32_t)f->data[2] << 16) |
           ((uint32_t)f->data[3] << 24);
}

static void test_empty_ring_pops_nothing_and_leaves_output_untouched(void **state)
{
    (void)state;
    static can_ring_t r;
    can_ring_init(&r);
    can_frame_t out = frame_n(77u);
    assert_false(can_ring_pop(&r, &out));
    assert_false(can_ring_peek(&r, &out));
    assert_int_equal(n_of(&out), 77u);
    assert_int_equal(can_ring_count(&r), 0u);
}

static void test_frames_come_out_in_order_with_all_bytes(void **state)
{
    (void)state;
    static can_ring_t r;
    can_ring_init(&r);
    for (uint32_t i = 0; i < 10u; i++) {
        can_frame_t f = frame_n(i * 1000u + 7u);
        assert_true(can_ring_push(&r, &f));
    }
    assert_int_equal(can_ring_count(&r), 10u);
    for (uint32_t i = 0; i < 10u; i++) {
        can_frame_t out, want = frame_n(i * 1000u + 7u);
        assert_true(can_ring_peek(&r, &out));
        assert_memory_equal(&out, &want, sizeof out);
        assert_true(can_ring_pop(&r, &out));
        assert_memory_equal(&out, &want, sizeof out);
    }
    assert_int_equal(can_ring_count(&r), 0u);
}

static void test_full_ring_refuses_and_counts_the_drop_keeping_old_frames(void **state)
{
    (void)state;
    static can_ring_t r;
    can_ring_init(&r);
    for (uint32_t i = 0; i < CAN_RING_CAPACITY; i++) {
        can_frame_t f = frame_n(i);
        assert_true(can_ring_push(&r, &f));
    }
    can_frame_t extra = frame_n(999u);
    assert_false(can_ring_push(&r, &extra));
    assert_false(can_ring_push(&r, &extra));
    assert_int_equal(r.dropped, 2u);
    assert_int_equal(can_ring_count(&r), CAN_RING_CAPACITY);
    can_frame_t out;
    assert_true(can_ring_pop(&r, &out));
    assert_int_equal(n_of(&out), 0u); /* the oldest survived */
    assert_true(can_ring_push(&r, &extra)); /* one slot free again */
}

static void test_counters_wrapping_past_2_pow_32_keep_order_and_capacity(void **state)
{
    (void)state;
    static can_ring_t r;
    can_ring_init(&r);
    r.head = r.tail = UINT32_MAX - 5u;
    for (uint32_t i = 0; i < CAN_RING_CAPACITY; i++) {
        can_frame_t f = frame_n(i);
        assert_true(can_ring_push(&r, &f));
    }
    can_frame_t extra = frame_n(1u);
    assert_false(can_ring_push(&r, &extra));
    assert_true(r.head < r.tail); /* head wrapped */
    for (uint32_t i = 0; i < CAN_RING_CAPACITY; i++) {
        can_frame_t out;
        assert_true(can_ring_pop(&r, &out));
        assert_int_equal(n_of(&out), i);
    }
    assert_int_equal(can_ring_count(&r), 0u);
}

/* A real producer thread and a real consumer thread, as the interrupt and
 * the main loop: every frame arrives once, in order, intact. */
#define STRESS_FRAMES 200000u
static can_ring_t stress_ring;

static void *producer(void *arg)
{
    (void)arg;
    for (uint32_t i = 0; i < STRESS_FRAMES;) {
        can_frame_t f = frame_n(i);
        if (can_ring_push(&stress_ring, &f)) {
            i++;
        }
    }
    return NULL;
}

static void test_concurrent_producer_and_consumer_lose_and_reorder_nothing(void **state)
{
    (void)state;
    can_ring_init(&stress_ring);
    pthread_t th;
    assert_int_equal(pthread_create(&th, NULL, producer, NULL), 0);
    uint32_t next = 0u, torn = 0u;
    while (next < STRESS_FRAMES) {
        can_frame_t out;
        if (can_ring_pop(&stress_ring, &out)) {
            const can_frame_t want = frame_n(next);
            if (memcmp(&out, &want, sizeof out) != 0) {
                torn++;
            }
            next++;
        }
    }
    assert_int_equal(pthread_join(th, NULL), 0);
    assert_int_equal(torn, 0u);
    assert_int_equal(next, STRESS_FRAMES);
    assert_int_equal(can_ring_count(&stress_ring), 0u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_empty_ring_pops_nothing_and_leaves_output_untouched),
        cmocka_unit_test(test_frames_come_out_in_order_with_all_bytes),
        cmocka_unit_test(test_full_ring_refuses_and_counts_the_drop_keeping_old_frames),
        cmocka_unit_test(test_counters_wrapping_past_2_pow_32_keep_order_and_capacity),
        cmocka_unit_test(test_concurrent_producer_and_consumer_lose_and_reorder_nothing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
