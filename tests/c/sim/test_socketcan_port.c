/* SPDX-License-Identifier: MIT */
/*
 * test_socketcan_port.c - the real-time SIL's SocketCAN port
 * (sim/sil/socketcan_port.c) on this kernel, which has no AF_CAN: the
 * port's socket is replaced by one end of an AF_UNIX datagram socket pair,
 * which keeps message boundaries and, non-blocking, refuses writes with
 * EAGAIN when full, as a busy CAN socket does with ENOBUFS. Proves:
 *   - error frames decode into the health the core is told (bus-off counted
 *     once and cleared by a restart, warning/passive/active, overflows,
 *     the controller's error counters);
 *   - scan_poll hands on only this node's 11-bit data frames, folds error
 *     frames into the health, skips everything else, keeps to its budget
 *     and names the interface when reading fails;
 *   - scan_send keeps the bus order when the socket is full (FIFO), drops
 *     and counts when the FIFO is full too, and counts hard errors;
 *   - scan_open refuses bad names and node ids with a clear message;
 *   - an rtnetlink RTM_NEWLINK answer (as the sja1000 driver's can0 gives
 *     it) parses into state, TEC/REC and the bus-off count, and folds into
 *     the health; other interfaces, vcan's answer and malformed ones do not.
 * The AF_CAN side itself (filters, binding, SO_RXQ_OVFL) runs end to end in
 * tests/python/e2e over vcan0.
 *
 * The port's functions are compiled into this test (it links no other copy).
 */
#include "../../../sim/sil/socketcan_port.c"

#include <fcntl.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#define NODE 3u

static scan_port_t port;
static int peer = -1;

static int setup_pair(void **state)
{
    int sv[2];
    (void)state;
    signal(SIGPIPE, SIG_IGN);
    memset(&port, 0, sizeof port);
    assert_int_equal(socketpair(AF_UNIX, SOCK_DGRAM, 0, sv), 0);
    assert_int_equal(fcntl(sv[0], F_SETFL, fcntl(sv[0], F_GETFL, 0) | O_NONBLOCK), 0);
    assert_int_equal(fcntl(sv[1], F_SETFL, fcntl(sv[1], F_GETFL, 0) | O_NONBLOCK), 0);
    port.fd = sv[0];
    peer = sv[1];
    port.node_id = NODE;
    memcpy(port.ifname, "pair0", 6);
    return 0;
}

static int teardown_pair(void **state)
{
    (void)state;
    scan_close(&port);
    if (peer >= 0) close(peer);
    peer = -1;
    return 0;
}

/* ---------------------------------------------------------- error frames */

static void test_bus_off_is_counted_once_and_cleared_by_a_restart(void **state)
{
    can_health_t h;
    const uint8_t none[8] = { 0 };
    (void)state;
    memset(&h, 0, sizeof h);
    scan_apply_error_frame(&h, CAN_ERR_BUSOFF, none);
    scan_apply_error_frame(&h, CAN_ERR_BUSOFF, none); /* still the same bus-off */
    assert_true(h.bus_off);
    assert_int_equal(h.bus_off_count, 1);
    scan_apply_error_frame(&h, CAN_ERR_RESTARTED, none);
    assert_false(h.bus_off);
    scan_apply_error_frame(&h, CAN_ERR_BUSOFF, none);
    assert_int_equal(h.bus_off_count, 2);
    h.bus_off_count = 255;
    scan_apply_error_frame(&h, CAN_ERR_RESTARTED, none);
    scan_apply_error_frame(&h, CAN_ERR_BUSOFF, none);
    assert_int_equal(h.bus_off_count, 255); /* saturates, never wraps to 0 */
}

static void test_controller_warning_passive_active_and_overflow(void **state)
{
    can_health_t h;
    uint8_t d[8] = { 0 };
    const uint8_t states[] = { CAN_ERR_CRTL_RX_WARNING, CAN_ERR_CRTL_TX_WARNING, CAN_ERR_CRTL_RX_PASSIVE,
                               CAN_ERR_CRTL_TX_PASSIVE };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof states; ++i) {
        memset(&h, 0, sizeof h);
        d[1] = states[i];
        scan_apply_error_frame(&h, CAN_ERR_CRTL, d);
        assert_true(h.error_passive_or_warning);
        d[1] = CAN_ERR_CRTL_ACTIVE;
        scan_apply_error_frame(&h, CAN_ERR_CRTL, d);
        assert_false(h.error_passive_or_warning);
    }
    memset(&h, 0, sizeof h);
    d[1] = CAN_ERR_CRTL_RX_OVERFLOW;
    scan_apply_error_frame(&h, CAN_ERR_CRTL, d);
    d[1] = CAN_ERR_CRTL_TX_OVERFLOW;
    scan_apply_error_frame(&h, CAN_ERR_CRTL, d);
    assert_int_equal(h.rx_dropped, 2);
    assert_false(h.error_passive_or_warning);
    /* the controller details are only read with the CRTL class bit */
    d[1] = CAN_ERR_CRTL_RX_PASSIVE;
    scan_apply_error_frame(&h, CAN_ERR_PROT, d);
    assert_false(h.error_passive_or_warning);
}

static void test_error_counters_are_taken_from_bytes_6_and_7(void **state)
{
    can_health_t h;
    uint8_t d[8] = { 0, 0, 0, 0, 0, 0, 128, 97 };
    (void)state;
    memset(&h, 0, sizeof h);
    scan_apply_error_frame(&h, CAN_ERR_CNT, d);
    assert_int_equal(h.tx_error_count, 128);
    assert_int_equal(h.rx_error_count, 97);
    d[6] = 200;
    scan_apply_error_frame(&h, CAN_ERR_BUSERROR, d); /* no CNT bit: counters stand */
    assert_int_equal(h.tx_error_count, 128);
}

/* ---------------------------------------------------------------- receive */

typedef struct {
    can_frame_t got[16];
    unsigned n;
} rx_log_t;

static void on_frame(void *ctx, const can_frame_t *f)
{
    rx_log_t *log = ctx;
    assert_true(log->n < 16u);
    log->got[log->n++] = *f;
}

static void put_raw(uint32_t can_id, uint8_t dlc, uint8_t fill)
{
    struct can_frame cf;
    memset(&cf, 0, sizeof cf);
    cf.can_id = can_id;
    cf.can_dlc = dlc;
    memset(cf.data, fill, sizeof cf.data);
    assert_int_equal(write(peer, &cf, sizeof cf), (ssize_t)sizeof cf);
}

static void test_poll_hands_on_only_this_nodes_data_frames(void **state)
{
    rx_log_t log;
    char err[128];
    can_health_t h;
    const char short_msg[5] = { 1, 2, 3, 4, 5 };
    (void)state;
    memset(&log, 0, sizeof log);
    put_raw((NODE << 5) | 1u, 3, 0xA1);                    /* ours: SetWeights, 3 bytes */
    put_raw(((NODE + 1u) << 5) | 1u, 8, 0xB2);             /* another node */
    put_raw(CAN_EFF_FLAG | (NODE << 5) | 1u, 8, 0xC3);     /* extended id, same low bits */
    put_raw(CAN_RTR_FLAG | (NODE << 5) | 2u, 0, 0);        /* remote frame */
    put_raw((NODE << 5) | 2u, 9, 0xD4);                    /* impossible length */
    assert_int_equal(write(peer, short_msg, sizeof short_msg), (ssize_t)sizeof short_msg);
    put_raw(CAN_ERR_FLAG | CAN_ERR_BUSOFF, 8, 0);          /* error frame */
    put_raw((NODE << 5) | 5u, 2, 0xE5);                    /* ours: Command */

    assert_int_equal(scan_poll(&port, 64, on_frame, &log, err, sizeof err), 8);
    assert_int_equal(log.n, 2);
    assert_int_equal(log.got[0].id, (NODE << 5) | 1u);
    assert_int_equal(log.got[0].dlc, 3);
    assert_int_equal(log.got[0].data[2], 0xA1);
    assert_int_equal(log.got[0].data[3], 0); /* bytes past the length are cleared */
    assert_int_equal(log.got[1].id, (NODE << 5) | 5u);
    assert_int_equal(log.got[1].dlc, 2);
    assert_int_equal(port.stats.rx_frames, 2);
    assert_int_equal(port.stats.rx_ignored, 5);
    assert_int_equal(port.stats.rx_error_frames, 1);
    assert_true(scan_take_health(&port, &h));
    assert_true(h.bus_off);
    assert_false(scan_take_health(&port, &h)); /* reported once */

    /* nothing left: 0, not an error */
    assert_int_equal(scan_poll(&port, 64, on_frame, &log, err, sizeof err), 0);
}

static void test_poll_keeps_to_its_budget_and_leaves_the_rest_queued(void **state)
{
    rx_log_t log;
    char err[128];
    unsigned i;
    (void)state;
    memset(&log, 0, sizeof log);
    for (i = 0; i < 5u; ++i) put_raw((NODE << 5) | 1u, 1, (uint8_t)i);
    assert_int_equal(scan_poll(&port, 2, on_frame, &log, err, sizeof err), 2);
    assert_int_equal(scan_poll(&port, 2, on_frame, &log, err, sizeof err), 2);
    assert_int_equal(scan_poll(&port, 2, on_frame, &log, err, sizeof err), 1);
    assert_int_equal(log.n, 5);
    for (i = 0; i < 5u; ++i) assert_int_equal(log.got[i].data[0], i); /* in bus order */
}

static void test_poll_failure_names_the_interface(void **state)
{
    rx_log_t log;
    char err[128];
    (void)state;
    memset(&log, 0, sizeof log);
    close(port.fd);
    port.fd = 1000; /* not open: EBADF */
    assert_int_equal(scan_poll(&port, 64, on_frame, &log, err, sizeof err), -1);
    assert_non_null(strstr(err, "reading CAN interface 'pair0' failed"));
    port.fd = -1;
}

/* --------------------------------------------------------------- transmit */

static can_frame_t numbered(unsigned seq)
{
    can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = (uint16_t)((NODE << 5) | 0x10u);
    f.dlc = 2;
    f.data[0] = (uint8_t)seq;
    f.data[1] = (uint8_t)(seq >> 8);
    return f;
}

/* Reads every frame waiting at the peer; returns how many, checks order. */
static unsigned drain_peer(unsigned *next_seq)
{
    struct can_frame cf;
    unsigned n = 0;
    while (read(peer, &cf, sizeof cf) == (ssize_t)sizeof cf) {
        const unsigned seq = (unsigned)cf.data[0] | ((unsigned)cf.data[1] << 8);
        assert_int_equal(cf.can_id, (NODE << 5) | 0x10u);
        assert_int_equal(cf.can_dlc, 2);
        assert_int_equal(seq, *next_seq);
        (*next_seq)++;
        n++;
    }
    return n;
}

static void test_send_keeps_bus_order_through_the_fifo_when_the_socket_is_full(void **state)
{
    unsigned seq = 0, next = 0, queued_at = 0, extra;
    (void)state;
    /* fill the socket until a frame has to wait in the FIFO */
    while (port.txq_count == 0u) {
        const can_frame_t f = numbered(seq);
        assert_true(seq < 10000u);
        assert_true(scan_send(&port, &f));
        seq++;
    }
    queued_at = seq - 1u;
    for (extra = 0; extra < 20u; ++extra) { /* more while it is full: all wait, in order */
        const can_frame_t f = numbered(seq++);
        assert_true(scan_send(&port, &f));
    }
    assert_int_equal(port.txq_count, 21);
    assert_int_equal(port.stats.tx_frames, queued_at);
    assert_int_equal(port.stats.tx_queue_max, 21);
    /* the bus takes frames again: flush until the FIFO is empty */
    while (port.txq_count > 0u) {
        (void)drain_peer(&next);
        scan_flush(&port);
    }
    (void)drain_peer(&next);
    assert_int_equal(next, seq); /* every frame arrived, none twice, in order */
    assert_int_equal(port.stats.tx_frames, seq);
    assert_int_equal(port.stats.tx_queued, 21);
    assert_int_equal(port.stats.tx_dropped, 0);
}

static void test_send_drops_and_counts_when_the_fifo_is_full_too(void **state)
{
    unsigned seq = 0, accepted = 0, next = 0;
    (void)state;
    while (port.txq_count < SCAN_TXQ_LEN) {
        const can_frame_t f = numbered(seq++);
        assert_true(scan_send(&port, &f));
        accepted++;
        assert_true(seq < 20000u);
    }
    {
        const can_frame_t f = numbered(seq);
        assert_false(scan_send(&port, &f)); /* refused, and the queue is untouched */
    }
    assert_int_equal(port.stats.tx_dropped, 1);
    assert_int_equal(port.txq_count, SCAN_TXQ_LEN);
    while (port.txq_count > 0u) {
        (void)drain_peer(&next);
        scan_flush(&port);
    }
    (void)drain_peer(&next);
    assert_int_equal(next, accepted); /* everything accepted went out, in order */
}

static void test_send_counts_a_hard_socket_error(void **state)
{
    const can_frame_t f = numbered(1);
    (void)state;
    close(peer); /* nobody at the other end: ECONNREFUSED, not "try later" */
    peer = -1;
    assert_false(scan_send(&port, &f));
    assert_int_equal(port.stats.tx_errors, 1);
    assert_int_equal(port.stats.tx_dropped, 1);
    assert_int_equal(port.txq_count, 0);
    assert_int_not_equal(port.last_tx_errno, 0);
}

/* -------------------------------------------------------------- netlink */

typedef struct {
    uint8_t b[512];
    size_t n;
} msg_buf_t;

/* Appends an attribute header + payload (4-byte aligned); returns its offset. */
static size_t put_attr(msg_buf_t *m, uint16_t type, const void *payload, size_t len)
{
    const size_t at = m->n;
    const uint16_t alen = (uint16_t)(4u + len);
    memcpy(m->b + at, &alen, 2);
    memcpy(m->b + at + 2u, &type, 2);
    if (len > 0u) memcpy(m->b + at + 4u, payload, len);
    m->n = at + ((alen + 3u) & ~3u);
    return at;
}

static void close_nest(msg_buf_t *m, size_t at)
{
    const uint16_t alen = (uint16_t)(m->n - at);
    memcpy(m->b + at, &alen, 2);
}

/* An RTM_NEWLINK for ifindex with IFLA_LINKINFO {kind, [data {state, berr}], [xstats]}. */
static void newlink(msg_buf_t *m, int ifindex, const char *kind, bool can_data, uint32_t state, uint16_t tx,
                    uint16_t rx, uint32_t bus_off)
{
    struct nlmsghdr nh;
    struct ifinfomsg ifi;
    const uint32_t mtu = 16;
    size_t li, data, start = m->n;
    memset(&nh, 0, sizeof nh);
    memset(&ifi, 0, sizeof ifi);
    ifi.ifi_index = ifindex;
    m->n += sizeof nh;
    memcpy(m->b + m->n, &ifi, sizeof ifi);
    m->n += sizeof ifi;
    (void)put_attr(m, IFLA_MTU, &mtu, sizeof mtu);
    li = put_attr(m, IFLA_LINKINFO | NLA_F_NESTED, NULL, 0);
    (void)put_attr(m, IFLA_INFO_KIND, kind, strlen(kind) + 1u);
    if (can_data) {
        struct can_berr_counter bc;
        struct can_device_stats ds;
        const uint32_t restart_ms = 100;
        bc.txerr = tx;
        bc.rxerr = rx;
        memset(&ds, 0, sizeof ds);
        ds.bus_off = bus_off;
        data = put_attr(m, IFLA_INFO_DATA | NLA_F_NESTED, NULL, 0);
        (void)put_attr(m, IFLA_CAN_RESTART_MS, &restart_ms, sizeof restart_ms);
        (void)put_attr(m, IFLA_CAN_STATE, &state, sizeof state);
        (void)put_attr(m, IFLA_CAN_BERR_COUNTER, &bc, sizeof bc);
        close_nest(m, data);
        (void)put_attr(m, IFLA_INFO_XSTATS, &ds, sizeof ds);
    }
    close_nest(m, li);
    nh.nlmsg_len = (uint32_t)(m->n - start);
    nh.nlmsg_type = RTM_NEWLINK;
    memcpy(m->b + start, &nh, sizeof nh);
}

static void test_netlink_answer_of_a_controller_gives_state_counters_and_bus_offs(void **state)
{
    msg_buf_t m;
    scan_link_t l;
    can_health_t h;
    (void)state;
    memset(&m, 0, sizeof m);
    newlink(&m, 5, "vcan", false, 0, 0, 0, 0);  /* another interface first */
    newlink(&m, 7, "can", true, CAN_STATE_ERROR_PASSIVE, 300, 97, 3);
    assert_int_equal(scan_link_parse(m.b, m.n, 7, &l), 1);
    assert_string_equal(l.kind, "can");
    assert_true(l.has_state && l.has_berr && l.has_xstats);
    assert_int_equal(l.state, CAN_STATE_ERROR_PASSIVE);
    assert_int_equal(l.txerr, 300);
    assert_int_equal(l.rxerr, 97);
    assert_int_equal(l.bus_off, 3);

    memset(&h, 0, sizeof h);
    scan_apply_link(&h, &l, 1); /* one bus-off before the robot started */
    assert_int_equal(h.tx_error_count, 255); /* saturates (TEC > 255 is bus-off) */
    assert_int_equal(h.rx_error_count, 97);
    assert_true(h.error_passive_or_warning);
    assert_false(h.bus_off);
    assert_int_equal(h.bus_off_count, 2);
    l.state = CAN_STATE_BUS_OFF;
    scan_apply_link(&h, &l, 1);
    assert_true(h.bus_off);
    assert_false(h.error_passive_or_warning);
    l.state = CAN_STATE_ERROR_ACTIVE;
    l.txerr = 0;
    l.bus_off = 2; /* error frames counted more than the kernel: the larger stands */
    h.bus_off_count = 4;
    scan_apply_link(&h, &l, 1);
    assert_false(h.bus_off || h.error_passive_or_warning);
    assert_int_equal(h.tx_error_count, 0);
    assert_int_equal(h.bus_off_count, 4);
}

static void test_netlink_without_device_stats_counts_bus_off_edges(void **state)
{
    scan_link_t l;
    can_health_t h;
    (void)state;
    memset(&l, 0, sizeof l);
    memset(&h, 0, sizeof h);
    l.has_state = true;
    l.state = CAN_STATE_BUS_OFF;
    scan_apply_link(&h, &l, 0);
    scan_apply_link(&h, &l, 0); /* the same bus-off, polled twice */
    assert_int_equal(h.bus_off_count, 1);
    l.state = CAN_STATE_ERROR_WARNING;
    scan_apply_link(&h, &l, 0);
    assert_true(h.error_passive_or_warning && !h.bus_off);
    assert_int_equal(h.tx_error_count, 0); /* no berr counter: counters stand */
}

static void test_netlink_vcan_other_interfaces_and_malformed_answers(void **state)
{
    msg_buf_t m;
    scan_link_t l;
    can_health_t h, before;
    struct nlmsghdr nh;
    (void)state;
    memset(&m, 0, sizeof m);
    newlink(&m, 4, "vcan", false, 0, 0, 0, 0);
    assert_int_equal(scan_link_parse(m.b, m.n, 9, &l), 0); /* not asked for */
    assert_int_equal(scan_link_parse(m.b, m.n, 4, &l), 1);
    assert_string_equal(l.kind, "vcan");
    assert_false(l.has_state || l.has_berr || l.has_xstats);
    memset(&h, 0x11, sizeof h);
    h.bus_off = false;
    h.error_passive_or_warning = false;
    before = h;
    scan_apply_link(&h, &l, 0); /* vcan says nothing: the health stands */
    assert_memory_equal(&h, &before, sizeof h);

    assert_int_equal(scan_link_parse(m.b, m.n - 1u, 4, &l), -1); /* truncated message */
    memcpy(&nh, m.b, sizeof nh);
    m.b[sizeof nh + sizeof(struct ifinfomsg)] = 200; /* first attribute longer than the message */
    assert_int_equal(scan_link_parse(m.b, m.n, 4, &l), -1);
    memset(&nh, 0, sizeof nh);
    nh.nlmsg_len = (uint32_t)(sizeof nh + sizeof(struct nlmsgerr));
    nh.nlmsg_type = NLMSG_ERROR;
    memset(m.b, 0, sizeof m.b);
    memcpy(m.b, &nh, sizeof nh);
    assert_int_equal(scan_link_parse(m.b, nh.nlmsg_len, 4, &l), -1);
}

/* ------------------------------------------------------------------ open */

static void test_open_refuses_bad_names_and_node_ids_clearly(void **state)
{
    scan_port_t p;
    char err[256];
    (void)state;
    assert_int_equal(scan_open(&p, "", 1, err, sizeof err), -1);
    assert_non_null(strstr(err, "interface name must be 1..15 characters"));
    assert_int_equal(scan_open(&p, "a-name-too-long0", 1, err, sizeof err), -1);
    assert_non_null(strstr(err, "a-name-too-long0"));
    assert_int_equal(scan_open(&p, "vcan0", 64, err, sizeof err), -1);
    assert_non_null(strstr(err, "node id must be 0..63, got 64"));
    assert_int_equal(p.fd, -1);
    /* an interface that does not exist: on a kernel without CAN the message
     * points at the VM runner, on one with CAN it says how to create it */
    assert_int_equal(scan_open(&p, "nosuchcan9", 1, err, sizeof err), -1);
    assert_true(strstr(err, "tools/vcan-vm/run") != NULL ||
                strstr(err, "no CAN interface 'nosuchcan9'") != NULL);
    assert_int_equal(p.fd, -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bus_off_is_counted_once_and_cleared_by_a_restart),
        cmocka_unit_test(test_controller_warning_passive_active_and_overflow),
        cmocka_unit_test(test_error_counters_are_taken_from_bytes_6_and_7),
        cmocka_unit_test_setup_teardown(test_poll_hands_on_only_this_nodes_data_frames, setup_pair,
                                        teardown_pair),
        cmocka_unit_test_setup_teardown(test_poll_keeps_to_its_budget_and_leaves_the_rest_queued, setup_pair,
                                        teardown_pair),
        cmocka_unit_test_setup_teardown(test_poll_failure_names_the_interface, setup_pair, teardown_pair),
        cmocka_unit_test_setup_teardown(test_send_keeps_bus_order_through_the_fifo_when_the_socket_is_full,
                                        setup_pair, teardown_pair),
        cmocka_unit_test_setup_teardown(test_send_drops_and_counts_when_the_fifo_is_full_too, setup_pair,
                                        teardown_pair),
        cmocka_unit_test_setup_teardown(test_send_counts_a_hard_socket_error, setup_pair, teardown_pair),
        cmocka_unit_test(test_open_refuses_bad_names_and_node_ids_clearly),
        cmocka_unit_test(test_netlink_answer_of_a_controller_gives_state_counters_and_bus_offs),
        cmocka_unit_test(test_netlink_without_device_stats_counts_bus_off_edges),
        cmocka_unit_test(test_netlink_vcan_other_interfaces_and_malformed_answers),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
