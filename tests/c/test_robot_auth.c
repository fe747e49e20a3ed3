/* SPDX-License-Identifier: MIT */
/*
 * test_robot_auth.c - the command authentication of docs/security.md through
 * robot_on_can_frame() / robot_tick(): a keyed robot applies a command only
 * after its Authenticator verifies with a fresh value; a missing, forged,
 * replayed or stale one is rejected with its own reason and leaves robot_t as
 * it was before the command arrived (except reject_count); the freshness
 * value is rebuilt across the 24-bit wrap, its reservation is persisted
 * before use and restored at provisioning; AuthSync answers with a MAC over
 * the host's nonce; an open robot says so and ignores Authenticators.
 *
 * The MACs here come from the same aes_cmac.c (checked on its own against
 * RFC 4493 and the cryptography package); the host side's independent
 * signer meets this code in the SIL and end-to-end tests.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "aes_cmac.h"
#include "auth.h"
#include "robot.h"
#include "robot_config.h"
#include "robot_test_hal.h"
#include "swipenav_can.h"

#define SIGNAL_NONE 255
#define SIG_AU_AUTH_ID 0
#define SIG_AU_RESERVED 1
#define SIG_AU_FRESHNESS 2
#define SIG_AU_MAC 3

static const uint8_t KEY[16] = { 0x2b, 0x7e, 0x15, 0x16, 0x28, 0xae, 0xd2, 0xa6,
                                 0xab, 0xf7, 0x15, 0x88, 0x09, 0xcf, 0x4f, 0x3c };

static robot_t robot;
static test_hal_t th;
static robot_t before;

/* the fake persistent store */
static struct {
    bool has_value;
    uint32_t value;
    bool fail_store;
    int stores;
} store;

static bool store_load(void *ctx, uint32_t *r)
{
    (void)ctx;
    if (!store.has_value) return false;
    *r = store.value;
    return true;
}

static bool store_save(void *ctx, uint32_t r)
{
    (void)ctx;
    if (store.fail_store) return false;
    store.has_value = true;
    store.value = r;
    store.stores++;
    return true;
}

static uint16_t bus_id(uint32_t cmd)
{
    return (uint16_t)(((uint32_t)robot.cfg.node_id << 5) | cmd);
}

static void init_robot(uint8_t node, bool keyed)
{
    robot_config_t cfg;
    robot_config_default(&cfg);
    cfg.node_id = node;
    robot_hal_t hal = test_hal_make(&th);
    hal.freshness_load = store_load;
    hal.freshness_store = store_save;
    assert_int_equal(robot_init(&robot, &cfg, &hal), 0);
    if (keyed) robot_provision_key(&robot, KEY);
}

static int setup(void **state)
{
    (void)state;
    memset(&store, 0, sizeof store);
    init_robot(3, true);
    return 0;
}

static int setup_open(void **state)
{
    (void)state;
    memset(&store, 0, sizeof store);
    init_robot(3, false);
    return 0;
}

static can_frame_t frame(uint32_t cmd, const uint8_t *data, uint8_t dlc)
{
    can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = bus_id(cmd);
    f.dlc = dlc;
    if (data != NULL) memcpy(f.data, data, dlc);
    return f;
}

static can_frame_t weights_frame(uint16_t w_o_raw)
{
    struct swipenav_can_set_weights_t m = { w_o_raw, 100, 1, 0 };
    uint8_t b[8] = { 0 };
    assert_int_equal(swipenav_can_set_weights_pack(b, &m, sizeof b), SWIPENAV_CAN_SET_WEIGHTS_LENGTH);
    return frame(SWIPENAV_CAN_SET_WEIGHTS_FRAME_ID, b, SWIPENAV_CAN_SET_WEIGHTS_LENGTH);
}

static can_frame_t goal_frame(int16_t x, int16_t y)
{
    struct swipenav_can_set_goal_t m = { x, y };
    uint8_t b[8] = { 0 };
    assert_int_equal(swipenav_can_set_goal_pack(b, &m, sizeof b), SWIPENAV_CAN_SET_GOAL_LENGTH);
    return frame(SWIPENAV_CAN_SET_GOAL_FRAME_ID, b, SWIPENAV_CAN_SET_GOAL_LENGTH);
}

/* docs/security.md "The MAC", written out here independently of auth.c */
static void mac_of(const can_frame_t *cmd, uint32_t f, uint8_t mac[4])
{
    uint8_t m[15], tag[16];
    size_t n = 0;
    m[n++] = robot.cfg.node_id;
    m[n++] = (uint8_t)(cmd->id & 0x1Fu);
    m[n++] = cmd->dlc;
    for (uint8_t i = 0; i < cmd->dlc; i++) m[n++] = cmd->data[i];
    m[n++] = (uint8_t)(f >> 24);
    m[n++] = (uint8_t)(f >> 16);
    m[n++] = (uint8_t)(f >> 8);
    m[n++] = (uint8_t)f;
    cmac_key_t k;
    cmac_key_init(&k, KEY);
    cmac_compute(&k, m, n, tag);
    memcpy(mac, tag, 4);
}

static can_frame_t authenticator(const can_frame_t *cmd, uint32_t f)
{
    uint8_t b[8];
    b[0] = (uint8_t)(cmd->id & 0x1Fu);
    b[1] = (uint8_t)f;
    b[2] = (uint8_t)(f >> 8);
    b[3] = (uint8_t)(f >> 16);
    mac_of(cmd, f, &b[4]);
    return frame(SWIPENAV_CAN_AUTHENTICATOR_FRAME_ID, b, 8);
}

static void rx(const can_frame_t *f)
{
    robot_on_can_frame(&robot, f);
}

static void send_signed(const can_frame_t *cmd, uint32_t f)
{
    const can_frame_t a = authenticator(cmd, f);
    rx(cmd);
    rx(&a);
}

static void ticks(int n)
{
    for (int i = 0; i < n; i++) robot_tick(&robot);
}

static void snapshot_before(void)
{
    memcpy(&before, &robot, sizeof robot);
    th.n_sent = 0;
}

/* One CommandReject with this content, and robot_t as in snapshot_before()
 * but reject_count + 1. */
static void assert_auth_rejected(uint32_t cmd, uint8_t reason, uint8_t signal, uint8_t dlc)
{
    robot_t after;
    memcpy(&after, &robot, sizeof robot);
    assert_int_equal(after.reject_count, (uint8_t)(before.reject_count + 1u));
    after.reject_count = before.reject_count;
    assert_memory_equal(&after, &before, sizeof robot);
    assert_int_equal(test_hal_count(&th, bus_id(SWIPENAV_CAN_COMMAND_REJECT_FRAME_ID), 0), 1);
    const can_frame_t *f = test_hal_last(&th, bus_id(SWIPENAV_CAN_COMMAND_REJECT_FRAME_ID));
    struct swipenav_can_command_reject_t r;
    assert_int_equal(swipenav_can_command_reject_unpack(&r, f->data, f->dlc), 0);
    assert_int_equal(r.rejected_id, cmd);
    assert_int_equal(r.reason, reason);
    assert_int_equal(r.signal, signal);
    assert_int_equal(r.length, dlc);
}

static fx_t staged_w_o(void)
{
    return robot.staged_w_o;
}

/* ---------------------------------------------------------------- tests */

static void test_signed_command_applies_only_after_its_authenticator(void **state)
{
    (void)state;
    const can_frame_t w = weights_frame(21700);
    rx(&w);
    assert_int_equal(robot.staged, 0); /* held, not applied */
    const can_frame_t a = authenticator(&w, 1);
    th.n_sent = 0;
    rx(&a);
    assert_int_equal(robot.staged & 1u, 1u);
    assert_int_equal(th.n_sent, 0); /* no reject */
    assert_int_equal(robot.auth.last, 1u);
}

static void test_command_without_authenticator_expires_as_auth_missing_and_changes_nothing(void **state)
{
    (void)state;
    ticks(3);
    snapshot_before();
    const can_frame_t g = goal_frame(1000, 2000);
    rx(&g);
    assert_false(robot.goal_set);
    ticks(19);
    assert_int_equal(test_hal_count(&th, bus_id(SWIPENAV_CAN_COMMAND_REJECT_FRAME_ID), 0), 0);
    robot_tick(&robot); /* the 20th tick of waiting */
    assert_int_equal(test_hal_count(&th, bus_id(SWIPENAV_CAN_COMMAND_REJECT_FRAME_ID), 0), 1);
    assert_false(robot.goal_set);
    assert_false(robot.auth.held);
    const can_frame_t *f = test_hal_last(&th, bus_id(SWIPENAV_CAN_COMMAND_REJECT_FRAME_ID));
    struct swipenav_can_command_reject_t r;
    assert_int_equal(swipenav_can_command_reject_unpack(&r, f->data, f->dlc), 0);
    assert_int_equal(r.rejected_id, SWIPENAV_CAN_SET_GOAL_FRAME_ID);
    assert_int_equal(r.reason, REJECT_AUTH_MISSING);
    assert_int_equal(r.length, SWIPENAV_CAN_SET_GOAL_LENGTH);
}

static void test_forged_mac_is_auth_bad_mac_and_changes_nothing(void **state)
{
    (void)state;
    const can_frame_t w = weights_frame(30000);
    send_signed(&w, 5); /* last = 5 */
    ticks(10);
    for (int bit = 0; bit < 32; bit++) {
        const can_frame_t g = goal_frame(500, -500);
        can_frame_t a = authenticator(&g, 6);
        a.data[4 + bit / 8] ^= (uint8_t)(1u << (bit % 8));
        snapshot_before();
        rx(&g);
        rx(&a);
        assert_auth_rejected(SWIPENAV_CAN_SET_GOAL_FRAME_ID, REJECT_AUTH_BAD_MAC, SIG_AU_MAC, 4);
        assert_int_equal(robot.auth.last, 5u);
    }
}

static void test_tampered_command_data_fails_the_mac(void **state)
{
    (void)state;
    const can_frame_t g = goal_frame(500, -500);
    const can_frame_t a = authenticator(&g, 1);
    can_frame_t g2 = g;
    g2.data[0] ^= 1u;
    snapshot_before();
    rx(&g2);
    rx(&a);
    assert_auth_rejected(SWIPENAV_CAN_SET_GOAL_FRAME_ID, REJECT_AUTH_BAD_MAC, SIG_AU_MAC, 4);
    /* the same MAC for another node's robot does not verify either */
    init_robot(4, true);
    can_frame_t g4 = goal_frame(500, -500);
    can_frame_t a4 = a;
    a4.id = bus_id(SWIPENAV_CAN_AUTHENTICATOR_FRAME_ID);
    snapshot_before();
    rx(&g4);
    rx(&a4);
    assert_auth_rejected(SWIPENAV_CAN_SET_GOAL_FRAME_ID, REJECT_AUTH_BAD_MAC, SIG_AU_MAC, 4);
}

static void test_replayed_pair_is_auth_replayed_and_older_is_auth_stale(void **state)
{
    (void)state;
    const can_frame_t w1 = weights_frame(1000);
    const can_frame_t a1 = authenticator(&w1, 7);
    const can_frame_t w2 = weights_frame(2000);
    const can_frame_t a2 = authenticator(&w2, 9);
    rx(&w1);
    rx(&a1);
    rx(&w2);
    rx(&a2);
    ticks(10); /* both applied; w_o = 2.0 */
    snapshot_before();
    rx(&w2);
    rx(&a2);
    assert_auth_rejected(SWIPENAV_CAN_SET_WEIGHTS_FRAME_ID, REJECT_AUTH_REPLAYED, SIG_AU_FRESHNESS, 5);
    snapshot_before();
    rx(&w1);
    rx(&a1);
    assert_auth_rejected(SWIPENAV_CAN_SET_WEIGHTS_FRAME_ID, REJECT_AUTH_STALE, SIG_AU_FRESHNESS, 5);
    assert_int_equal(robot.auth.last, 9u);
}

static void test_authenticator_pairing_errors_are_auth_missing(void **state)
{
    (void)state;
    /* no held command: names the Authenticator itself */
    const can_frame_t g = goal_frame(1, 2);
    const can_frame_t a = authenticator(&g, 1);
    snapshot_before();
    rx(&a);
    assert_auth_rejected(SWIPENAV_CAN_AUTHENTICATOR_FRAME_ID, REJECT_AUTH_MISSING, SIGNAL_NONE, 8);

    /* linker names another command */
    const can_frame_t w = weights_frame(100);
    snapshot_before();
    rx(&w);
    rx(&a);
    assert_auth_rejected(SWIPENAV_CAN_SET_WEIGHTS_FRAME_ID, REJECT_AUTH_MISSING, SIG_AU_AUTH_ID, 5);

    /* reserved bits set */
    can_frame_t ar = authenticator(&g, 1);
    ar.data[0] |= 0x20u;
    snapshot_before();
    rx(&g);
    rx(&ar);
    assert_auth_rejected(SWIPENAV_CAN_SET_GOAL_FRAME_ID, REJECT_AUTH_MISSING, SIG_AU_RESERVED, 4);

    /* an Authenticator of the wrong length */
    can_frame_t as = authenticator(&g, 1);
    as.dlc = 7;
    snapshot_before();
    rx(&g);
    rx(&as);
    assert_auth_rejected(SWIPENAV_CAN_SET_GOAL_FRAME_ID, REJECT_AUTH_MISSING, SIGNAL_NONE, 4);
}

static void test_second_command_drops_the_held_one_and_is_authenticated_itself(void **state)
{
    (void)state;
    const can_frame_t g = goal_frame(1000, 0);
    const can_frame_t w = weights_frame(4000);
    rx(&g);
    th.n_sent = 0;
    rx(&w);
    const can_frame_t *f = test_hal_last(&th, bus_id(SWIPENAV_CAN_COMMAND_REJECT_FRAME_ID));
    assert_non_null(f);
    struct swipenav_can_command_reject_t r;
    assert_int_equal(swipenav_can_command_reject_unpack(&r, f->data, f->dlc), 0);
    assert_int_equal(r.rejected_id, SWIPENAV_CAN_SET_GOAL_FRAME_ID);
    assert_int_equal(r.reason, REJECT_AUTH_MISSING);
    const can_frame_t a = authenticator(&w, 1);
    rx(&a);
    assert_false(robot.goal_set);
    assert_int_equal(robot.staged & 1u, 1u);
}

static void test_freshness_rebuilt_across_the_24_bit_wrap(void **state)
{
    (void)state;
    store.has_value = true;
    store.value = 0x00FFFFF0u;
    init_robot(3, true);
    assert_int_equal(robot.auth.last, 0x00FFFFF0u);
    const can_frame_t w = weights_frame(1234);
    send_signed(&w, 0x01000005u); /* on the bus: 0x000005 */
    assert_int_equal(robot.auth.last, 0x01000005u);
    assert_int_equal(robot.staged & 1u, 1u);
    /* a value 2^23 or more ahead is read as an old one: its MAC fails */
    const can_frame_t w2 = weights_frame(1235);
    snapshot_before();
    send_signed(&w2, 0x01000005u + 0x00800000u);
    assert_auth_rejected(SWIPENAV_CAN_SET_WEIGHTS_FRAME_ID, REJECT_AUTH_BAD_MAC, SIG_AU_MAC, 5);
}

static void test_freshness_below_zero_cannot_verify(void **state)
{
    (void)state;
    /* last = 0: a bus value 0xFFFFFF is F = -1, no such value */
    const can_frame_t w = weights_frame(1234);
    can_frame_t a = authenticator(&w, 0x00FFFFFFu);
    snapshot_before();
    rx(&w);
    rx(&a);
    assert_auth_rejected(SWIPENAV_CAN_SET_WEIGHTS_FRAME_ID, REJECT_AUTH_BAD_MAC, SIG_AU_MAC, 5);
}

static void test_reservation_is_persisted_before_use_once_per_step(void **state)
{
    (void)state;
    const can_frame_t w = weights_frame(1000);
    send_signed(&w, 1);
    assert_int_equal(store.stores, 1);
    assert_int_equal(store.value, 1u + 1024u);
    for (uint32_t f = 2; f <= 1025; f++) {
        send_signed(&w, f);
    }
    assert_int_equal(store.stores, 1);
    send_signed(&w, 1026);
    assert_int_equal(store.stores, 2);
    assert_int_equal(store.value, 1026u + 1024u);
    assert_int_equal(robot.auth.last, 1026u);
}

static void test_store_failure_is_auth_store_failed_and_changes_nothing(void **state)
{
    (void)state;
    store.fail_store = true;
    const can_frame_t w = weights_frame(1000);
    snapshot_before();
    send_signed(&w, 1);
    assert_auth_rejected(SWIPENAV_CAN_SET_WEIGHTS_FRAME_ID, REJECT_AUTH_STORE_FAILED, SIG_AU_FRESHNESS, 5);
    assert_int_equal(robot.auth.last, 0u);
}

static void test_restored_reservation_rejects_what_came_before_the_reset(void **state)
{
    (void)state;
    const can_frame_t w = weights_frame(1000);
    const can_frame_t a = authenticator(&w, 3);
    rx(&w);
    rx(&a);
    assert_int_equal(store.value, 3u + 1024u);
    /* power cycle: a new robot_t, the store keeps 1027 */
    init_robot(3, true);
    assert_int_equal(robot.auth.last, 1027u);
    snapshot_before();
    rx(&w);
    rx(&a);
    assert_auth_rejected(SWIPENAV_CAN_SET_WEIGHTS_FRAME_ID, REJECT_AUTH_STALE, SIG_AU_FRESHNESS, 5);
    send_signed(&w, 1028);
    assert_int_equal(robot.auth.last, 1028u);
}

static void test_auth_sync_answers_with_a_mac_over_the_nonce(void **state)
{
    (void)state;
    const can_frame_t w = weights_frame(1000);
    send_signed(&w, 77);
    const uint8_t nonce[4] = { 0xde, 0xad, 0xbe, 0xef };
    const can_frame_t q = frame(SWIPENAV_CAN_AUTH_SYNC_REQUEST_FRAME_ID, nonce, 4);
    snapshot_before();
    rx(&q);
    assert_memory_equal(&robot, &before, sizeof robot); /* changes nothing */
    const can_frame_t *s = test_hal_last(&th, bus_id(SWIPENAV_CAN_AUTH_SYNC_FRAME_ID));
    assert_non_null(s);
    assert_int_equal(s->dlc, 8);
    struct swipenav_can_auth_sync_t m;
    assert_int_equal(swipenav_can_auth_sync_unpack(&m, s->data, s->dlc), 0);
    assert_int_equal(m.freshness, 77u);
    const uint8_t msg[11] = { 3, SWIPENAV_CAN_AUTH_SYNC_FRAME_ID, 4, 0xde, 0xad, 0xbe, 0xef, 0, 0, 0, 77 };
    cmac_key_t k;
    cmac_key_init(&k, KEY);
    assert_true(cmac_verify(&k, msg, sizeof msg, &s->data[4], 4));
    /* a request of the wrong length: bad_length, no answer */
    const can_frame_t q3 = frame(SWIPENAV_CAN_AUTH_SYNC_REQUEST_FRAME_ID, nonce, 3);
    snapshot_before();
    rx(&q3);
    assert_auth_rejected(SWIPENAV_CAN_AUTH_SYNC_REQUEST_FRAME_ID, REJECT_BAD_LENGTH, SIGNAL_NONE, 3);
    assert_int_equal(test_hal_count(&th, bus_id(SWIPENAV_CAN_AUTH_SYNC_FRAME_ID), 0), 0);
}

static void test_unsigned_heartbeat_does_not_arm_the_watchdog(void **state)
{
    (void)state;
    const uint8_t b[1] = { 1 };
    const can_frame_t hb = frame(SWIPENAV_CAN_HEARTBEAT_FRAME_ID, b, 1);
    rx(&hb);
    ticks(25);
    assert_false(robot.watchdog_armed);
    send_signed(&hb, 1);
    assert_true(robot.watchdog_armed);
}

static void test_signed_command_still_gets_its_own_checks(void **state)
{
    (void)state;
    /* authentic but out of range: its own reject, and the value is used up */
    const can_frame_t w = weights_frame(60000); /* w_o 60 > 50 */
    th.n_sent = 0;
    send_signed(&w, 4);
    const can_frame_t *f = test_hal_last(&th, bus_id(SWIPENAV_CAN_COMMAND_REJECT_FRAME_ID));
    assert_non_null(f);
    struct swipenav_can_command_reject_t r;
    assert_int_equal(swipenav_can_command_reject_unpack(&r, f->data, f->dlc), 0);
    assert_int_equal(r.reason, REJECT_OUT_OF_RANGE);
    assert_int_equal(robot.auth.last, 4u);
}

static void test_status_says_open_or_secured(void **state)
{
    (void)state;
    ticks(200);
    const can_frame_t *s = test_hal_last(&th, bus_id(SWIPENAV_CAN_STATUS_FRAME_ID));
    struct swipenav_can_status_t m;
    assert_non_null(s);
    assert_int_equal(swipenav_can_status_unpack(&m, s->data, s->dlc), 0);
    assert_int_equal(m.auth_open, 0);
    init_robot(3, false);
    ticks(200);
    s = test_hal_last(&th, bus_id(SWIPENAV_CAN_STATUS_FRAME_ID));
    assert_int_equal(swipenav_can_status_unpack(&m, s->data, s->dlc), 0);
    assert_int_equal(m.auth_open, 1);
}

static void test_open_robot_applies_at_once_and_ignores_authenticators(void **state)
{
    (void)state;
    const can_frame_t w = weights_frame(5000);
    rx(&w);
    assert_int_equal(robot.staged & 1u, 1u);
    const can_frame_t a = authenticator(&w, 1);
    snapshot_before();
    rx(&a);
    assert_memory_equal(&robot, &before, sizeof robot);
    assert_int_equal(th.n_sent, 0);
    /* AuthSync of an open robot: zeros */
    const uint8_t nonce[4] = { 1, 2, 3, 4 };
    const can_frame_t q = frame(SWIPENAV_CAN_AUTH_SYNC_REQUEST_FRAME_ID, nonce, 4);
    rx(&q);
    const can_frame_t *s = test_hal_last(&th, bus_id(SWIPENAV_CAN_AUTH_SYNC_FRAME_ID));
    assert_non_null(s);
    const uint8_t zeros[8] = { 0 };
    assert_memory_equal(s->data, zeros, 8);
}

static void test_reset_keeps_the_key_and_the_freshness(void **state)
{
    (void)state;
    uint8_t c[2] = { 3, 0 }; /* reset */
    const can_frame_t reset = frame(SWIPENAV_CAN_COMMAND_FRAME_ID, c, 2);
    send_signed(&reset, 10);
    ticks(2);
    assert_true(robot.auth.provisioned);
    assert_int_equal(robot.auth.last, 10u);
    (void)staged_w_o;
}

static void test_dlc_above_8_is_held_as_8(void **state)
{
    (void)state;
    can_frame_t w = weights_frame(1000);
    w.dlc = 9; /* classic CAN DLC 9..15 carries 8 bytes: the first of them */
    rx(&w);
    assert_true(robot.auth.held);
    assert_int_equal(robot.auth.held_frame.dlc, 8);
    /* the MAC covers the 8 bytes read; then the length check of SetWeights */
    can_frame_t w8 = w;
    w8.dlc = 8;
    const can_frame_t a = authenticator(&w8, 1);
    th.n_sent = 0;
    rx(&a);
    const can_frame_t *f = test_hal_last(&th, bus_id(SWIPENAV_CAN_COMMAND_REJECT_FRAME_ID));
    assert_non_null(f);
    struct swipenav_can_command_reject_t r;
    assert_int_equal(swipenav_can_command_reject_unpack(&r, f->data, f->dlc), 0);
    assert_int_equal(r.reason, REJECT_BAD_LENGTH);
    assert_int_equal(r.length, 8);
    assert_int_equal(robot.auth.last, 1u);
}

static void test_mac_message_refuses_a_dlc_above_8(void **state)
{
    (void)state;
    uint8_t d[8] = { 0 }, out[AUTH_MSG_MAX];
    assert_int_equal(auth_message(1, 2, 8, d, 3, out), 15);
    expect_assert_failure(auth_message(1, 2, 9, d, 3, out));
}

static void test_freshness_near_the_top_of_the_counter(void **state)
{
    (void)state;
    store.has_value = true;
    store.value = 0xFFFFF000u;
    init_robot(3, true);
    const can_frame_t w = weights_frame(1000);
    /* F = 0xFFFFFFF0: the reservation saturates at 2^32 - 1 */
    send_signed(&w, 0xFFFFFFF0u);
    assert_int_equal(robot.auth.last, 0xFFFFFFF0u);
    assert_int_equal(store.value, 0xFFFFFFFFu);
    /* F = 2^32 - 1 (the last value) is still accepted */
    send_signed(&w, 0xFFFFFFFFu);
    assert_int_equal(robot.auth.last, 0xFFFFFFFFu);
    /* beyond it the counter is spent: a frame signed over the wrapped value
     * must not be taken as old (it would verify) but as unverifiable */
    snapshot_before();
    send_signed(&w, 0x00000004u);
    assert_auth_rejected(SWIPENAV_CAN_SET_WEIGHTS_FRAME_ID, REJECT_AUTH_BAD_MAC, SIG_AU_MAC, 5);
}

static void test_freshness_just_above_zero(void **state)
{
    (void)state;
    /* last = 1: F = 0 is a real older value (its MAC verifies): stale */
    const can_frame_t w = weights_frame(1000);
    send_signed(&w, 1);
    snapshot_before();
    send_signed(&w, 0);
    assert_auth_rejected(SWIPENAV_CAN_SET_WEIGHTS_FRAME_ID, REJECT_AUTH_STALE, SIG_AU_FRESHNESS, 5);
    /* last = 1, bus 0xFFFFFF would be F = -1: no such value, even when the
     * MAC was made over 2^32 - 1 */
    snapshot_before();
    send_signed(&w, 0xFFFFFFFFu);
    assert_auth_rejected(SWIPENAV_CAN_SET_WEIGHTS_FRAME_ID, REJECT_AUTH_BAD_MAC, SIG_AU_MAC, 5);
}

static void test_robot_without_a_store_still_authenticates(void **state)
{
    (void)state;
    robot_config_t cfg;
    robot_config_default(&cfg);
    cfg.node_id = 3;
    robot_hal_t hal = test_hal_make(&th); /* no freshness hooks */
    assert_int_equal(robot_init(&robot, &cfg, &hal), 0);
    robot_provision_key(&robot, KEY);
    assert_int_equal(robot.auth.last, 0u);
    const can_frame_t w = weights_frame(1000);
    send_signed(&w, 1);
    assert_int_equal(robot.auth.last, 1u);
    assert_int_equal(robot.staged & 1u, 1u);
}

static void test_every_state_changing_command_is_held_for_its_authenticator(void **state)
{
    (void)state;
    static const uint8_t lens[8] = { 0, SWIPENAV_CAN_SET_WEIGHTS_LENGTH, SWIPENAV_CAN_SET_GOAL_LENGTH,
                                     SWIPENAV_CAN_OBSTACLE_SET_LENGTH, SWIPENAV_CAN_OBSTACLE_REMOVE_LENGTH,
                                     SWIPENAV_CAN_COMMAND_LENGTH, SWIPENAV_CAN_HEARTBEAT_LENGTH,
                                     SWIPENAV_CAN_SET_NAV_PARAMS_LENGTH };
    const uint8_t zeros[8] = { 0 };
    for (uint32_t cmd = 1; cmd <= 7; cmd++) {
        const can_frame_t c = frame(cmd, zeros, lens[cmd]);
        rx(&c);
        assert_true(robot.auth.held);
        th.n_sent = 0;
        ticks(AUTH_HOLD_TIMEOUT_MS);
        const can_frame_t *f = test_hal_last(&th, bus_id(SWIPENAV_CAN_COMMAND_REJECT_FRAME_ID));
        assert_non_null(f);
        struct swipenav_can_command_reject_t r;
        assert_int_equal(swipenav_can_command_reject_unpack(&r, f->data, f->dlc), 0);
        assert_int_equal(r.rejected_id, cmd);
        assert_int_equal(r.reason, REJECT_AUTH_MISSING);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_signed_command_applies_only_after_its_authenticator, setup),
        cmocka_unit_test_setup(test_command_without_authenticator_expires_as_auth_missing_and_changes_nothing, setup),
        cmocka_unit_test_setup(test_forged_mac_is_auth_bad_mac_and_changes_nothing, setup),
        cmocka_unit_test_setup(test_tampered_command_data_fails_the_mac, setup),
        cmocka_unit_test_setup(test_replayed_pair_is_auth_replayed_and_older_is_auth_stale, setup),
        cmocka_unit_test_setup(test_authenticator_pairing_errors_are_auth_missing, setup),
        cmocka_unit_test_setup(test_second_command_drops_the_held_one_and_is_authenticated_itself, setup),
        cmocka_unit_test_setup(test_freshness_rebuilt_across_the_24_bit_wrap, setup),
        cmocka_unit_test_setup(test_freshness_below_zero_cannot_verify, setup),
        cmocka_unit_test_setup(test_reservation_is_persisted_before_use_once_per_step, setup),
        cmocka_unit_test_setup(test_store_failure_is_auth_store_failed_and_changes_nothing, setup),
        cmocka_unit_test_setup(test_restored_reservation_rejects_what_came_before_the_reset, setup),
        cmocka_unit_test_setup(test_auth_sync_answers_with_a_mac_over_the_nonce, setup),
        cmocka_unit_test_setup(test_unsigned_heartbeat_does_not_arm_the_watchdog, setup),
        cmocka_unit_test_setup(test_signed_command_still_gets_its_own_checks, setup),
        cmocka_unit_test_setup(test_status_says_open_or_secured, setup),
        cmocka_unit_test_setup(test_open_robot_applies_at_once_and_ignores_authenticators, setup_open),
        cmocka_unit_test_setup(test_reset_keeps_the_key_and_the_freshness, setup),
        cmocka_unit_test_setup(test_dlc_above_8_is_held_as_8, setup),
        cmocka_unit_test_setup(test_every_state_changing_command_is_held_for_its_authenticator, setup),
        cmocka_unit_test_setup(test_mac_message_refuses_a_dlc_above_8, setup),
        cmocka_unit_test_setup(test_freshness_near_the_top_of_the_counter, setup),
        cmocka_unit_test_setup(test_freshness_just_above_zero, setup),
        cmocka_unit_test_setup(test_robot_without_a_store_still_authenticates, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
