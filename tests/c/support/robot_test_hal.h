/* SPDX-License-Identifier: MIT */
/*
 * robot_test_hal.h - a recording fake of the robot HAL (hal.h) for the core's
 * unit tests: captures every CAN frame the core sends and the last motor
 * voltages; the test sets the encoder counts. Header-only (static inline) so
 * it adds no symbols to the other test programs.
 */
#ifndef SWIPENAV_ROBOT_TEST_HAL_H
#define SWIPENAV_ROBOT_TEST_HAL_H

#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "hal.h"

#define TEST_HAL_MAX_FRAMES 4096

typedef struct {
    can_frame_t sent[TEST_HAL_MAX_FRAMES];
    int n_sent;
    int n_refused;
    bool tx_full;              /* make can_send() refuse */
    fx_t volts_r, volts_l;
    int motor_calls;
    uint32_t enc_r, enc_l;
} test_hal_t;

static inline bool test_hal_can_send(void *ctx, const can_frame_t *f)
{
    test_hal_t *h = (test_hal_t *)ctx;
    if (h->tx_full || h->n_sent >= TEST_HAL_MAX_FRAMES) {
        h->n_refused++;
        return false;
    }
    h->sent[h->n_sent++] = *f;
    return true;
}

static inline void test_hal_motor(void *ctx, fx_t vr, fx_t vl)
{
    test_hal_t *h = (test_hal_t *)ctx;
    h->volts_r = vr;
    h->volts_l = vl;
    h->motor_calls++;
}

static inline void test_hal_encoder(void *ctx, uint32_t *r, uint32_t *l)
{
    test_hal_t *h = (test_hal_t *)ctx;
    *r = h->enc_r;
    *l = h->enc_l;
}

static inline robot_hal_t test_hal_make(test_hal_t *h)
{
    robot_hal_t hal;
    memset(&hal, 0, sizeof(hal)); /* hooks a test does not set stay NULL */
    memset(h, 0, sizeof(*h));
    hal.ctx = h;
    hal.can_send = test_hal_can_send;
    hal.motor_set_voltage = test_hal_motor;
    hal.encoder_read = test_hal_encoder;
    return hal;
}

/* Number of sent frames with this bus id from index `from` on. */
static inline int test_hal_count(const test_hal_t *h, uint16_t id, int from)
{
    int n = 0;
    for (int i = from; i < h->n_sent; i++) {
        if (h->sent[i].id == id) n++;
    }
    return n;
}

/* Last sent frame with this bus id, or NULL. */
static inline const can_frame_t *test_hal_last(const test_hal_t *h, uint16_t id)
{
    for (int i = h->n_sent - 1; i >= 0; i--) {
        if (h->sent[i].id == id) return &h->sent[i];
    }
    return NULL;
}

#endif
