/* SPDX-License-Identifier: MIT */
/*
 * socketcan_port.h - the SIL's CAN "controller" on Linux SocketCAN: one raw
 * AF_CAN socket bound to a named interface (vcan0, can0), non-blocking, with
 * kernel filters for exactly this node's ids and all error-frame classes.
 * Used by the real-time SIL (main_socketcan.c); sim/ only, not firmware.
 *
 * Receive filter (CAN_RAW_FILTER): id (node << 5), mask 0x7E0 | EFF | RTR:
 * every 11-bit data frame whose upper 6 bits are this node id, i.e.
 * command ids 0..31 (the core ignores the robot->host ids 16..20 it would
 * see from another robot with the same id; there should be none). Extended
 * and remote frames never match. Frames of other nodes never reach the
 * process at all, so a busy bus costs the SIL nothing.
 *
 * Error frames (CAN_RAW_ERR_FILTER = CAN_ERR_MASK): counted, decoded into a
 * can_health_t (bus-off, error-passive/warning, the controller's error
 * counters when the driver reports them) for robot_set_can_health(). A
 * virtual bus (vcan) never makes them; a real controller (can0) does, and a
 * test can inject them on vcan with an error-flagged frame.
 *
 * Dropped receptions: SO_RXQ_OVFL (frames the kernel dropped because our
 * socket queue was full) plus controller RX overflows from error frames.
 *
 * Transmission: write() never blocks; on EAGAIN/ENOBUFS the frame goes to a
 * small FIFO (SCAN_TXQ_LEN) flushed first on every later send and at every
 * tick, so the order on the bus is the order the core sent in. When the FIFO
 * is full the send fails and the core counts it.
 */
#ifndef SWIPENAV_SIM_SOCKETCAN_PORT_H
#define SWIPENAV_SIM_SOCKETCAN_PORT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hal.h"

#define SCAN_TXQ_LEN 64u
#define SCAN_IFNAME_MAX 16u

typedef struct {
    uint64_t rx_frames;          /* data frames for this node, handed on */
    uint64_t rx_error_frames;    /* error frames from the interface */
    uint64_t rx_kernel_dropped;  /* SO_RXQ_OVFL: frames lost, socket queue full */
    uint64_t rx_ignored;         /* frames the filter let through but we skip (should stay 0) */
    uint64_t tx_frames;          /* frames written to the socket */
    uint64_t tx_queued;          /* frames that had to wait in the TX FIFO */
    uint64_t tx_dropped;         /* FIFO full, or a hard socket error */
    uint64_t tx_errors;          /* write() failures other than EAGAIN/ENOBUFS */
    unsigned tx_queue_max;       /* deepest the FIFO got */
} scan_stats_t;

typedef struct {
    int fd;
    int ifindex;
    char ifname[SCAN_IFNAME_MAX];
    uint8_t node_id;
    can_frame_t txq[SCAN_TXQ_LEN];
    unsigned txq_head, txq_count;
    scan_stats_t stats;
    can_health_t health;         /* what the core is told */
    bool health_changed;         /* since the last scan_take_health() */
    int last_tx_errno;
} scan_port_t;

/* Opens, filters and binds. 0, or -1 with err naming the interface and why
 * (no such interface, kernel without CAN, ...). */
int scan_open(scan_port_t *port, const char *ifname, uint8_t node_id, char *err, size_t err_len);
void scan_close(scan_port_t *port);

/* Reads up to budget frames without blocking; calls on_frame for each data
 * frame, folds error frames into the health. Returns the number of frames
 * read (data + error), or -1 on a socket error (errno kept, err filled). */
typedef void (*scan_rx_fn)(void *ctx, const can_frame_t *frame);
int scan_poll(scan_port_t *port, unsigned budget, scan_rx_fn on_frame, void *ctx, char *err,
              size_t err_len);

/* Queue-or-send one frame (never blocks). false when it had to be dropped. */
bool scan_send(scan_port_t *port, const can_frame_t *frame);
/* Writes queued frames until the socket refuses again. */
void scan_flush(scan_port_t *port);

/* The current health, and whether it changed since the last call. */
bool scan_take_health(scan_port_t *port, can_health_t *out);

/* Decodes one error frame (Linux CAN_ERR_* classes in can_id, details in
 * data[]) into *health; exposed for the unit test. */
void scan_apply_error_frame(can_health_t *health, uint32_t can_id, const uint8_t data[8]);

#endif
