/* SPDX-License-Identifier: MIT */
/*
 * hw_bxcan.c - bxCAN1 driver (RM0090 chapter 32).
 *
 * - Init mode handshake (INRQ/INAK, SLEEP/SLAK) with bounded waits.
 * - CAN_BTR from bxcan_timing_compute() for the APB1 clock actually running.
 * - Filter bank 0 in 32-bit mask mode: exactly this node's 32 command ids
 *   ((node << 5) | 0..31), standard data frames, into FIFO0.
 * - FIFO0 message-pending interrupt: every frame goes into the lock-free RX
 *   ring that the main loop drains into robot_on_can_frame() (never called
 *   from here: hal.h forbids calling the core from an interrupt that can
 *   preempt robot_tick()).
 * - TX: can_send_frame() (main loop) pushes into a TX ring and pends the TX
 *   interrupt, the only consumer, which fills the three mailboxes; TXFP
 *   sends them in request order. The mailbox-empty interrupt refills.
 * - Errors: ABOM recovers from bus-off automatically after 128 x 11
 *   recessive bits; the status-change interrupt counts bus-off entries; TEC,
 *   REC and the warning/passive flags come from CAN_ESR at each read.
 */
#include <stddef.h>

#include "bxcan_calc.h"
#include "port_hw.h"
#include "stm32f4_regs.h"

#define CAN_WAIT_POLLS 1000000u /* >= 6 ms at 168 MHz; leaving init needs 11 bits (22 us) */

static can_ring_t *rx_ring;
static can_ring_t *tx_ring;
static volatile uint32_t bus_off_events;  /* written by the SCE interrupt only */
static volatile uint32_t fifo_overruns;   /* written by the RX interrupt only */
static volatile uint32_t tx_errors;       /* written by the TX interrupt only */
static volatile bool last_bus_off;        /* SCE interrupt only */
static uint32_t btr_value;

uint32_t can_timing_btr(void) { return btr_value; }

can_status_t can_init(uint32_t pclk1_hz, uint32_t bitrate, uint8_t node_id,
                      can_ring_t *rx, can_ring_t *tx)
{
    static const board_pin_t pin_rx = BOARD_PIN_CAN_RX;
    static const board_pin_t pin_tx = BOARD_PIN_CAN_TX;
    bxcan_timing_t timing;
    if (bxcan_timing_compute(pclk1_hz, bitrate, BXCAN_SAMPLE_POINT_DEFAULT_PERMILLE, &timing) != 0) {
        return CAN_BAD_BITRATE;
    }
    btr_value = bxcan_timing_btr(&timing, false, false);
    rx_ring = rx;
    tx_ring = tx;
    can_ring_init(rx);
    can_ring_init(tx);

    RCC->APB1ENR |= RCC_APB1ENR_CAN1EN;
    RCC->APB1RSTR |= RCC_APB1RSTR_CAN1RST;
    RCC->APB1RSTR &= ~RCC_APB1RSTR_CAN1RST;
    (void)RCC->APB1ENR;
    /* RX pulled up: an unwired input reads recessive, so leaving init mode
     * does not wait forever on a floating pin. */
    gpio_alt(&pin_rx, GPIO_PULL_UP);
    gpio_alt(&pin_tx, GPIO_PULL_NONE);

    /* Leave sleep, request init (RM0090 32.4.1). */
    CAN1->MCR = (CAN1->MCR & ~CAN_MCR_SLEEP) | CAN_MCR_INRQ;
    if (!hw_wait(&CAN1->MSR, CAN_MSR_INAK | CAN_MSR_SLAK, CAN_MSR_INAK, CAN_WAIT_POLLS)) {
        return CAN_INIT_ENTER_TIMEOUT;
    }
    CAN1->MCR = CAN_MCR_INRQ | CAN_MCR_ABOM | CAN_MCR_TXFP | CAN_MCR_DBF;
    CAN1->BTR = btr_value;

    /* Filters (RM0090 32.7.4): banks 0..13 for CAN1, bank 0 only active. */
    uint32_t fr1, fr2;
    bxcan_filter_mask32_for_node(node_id, &fr1, &fr2);
    CAN1->FMR = CAN_FMR_FINIT | (14u << CAN_FMR_CAN2SB_POS);
    CAN1->FA1R = 0u;
    CAN1->FM1R &= ~1u;   /* bank 0: identifier mask mode */
    CAN1->FS1R |= 1u;    /* bank 0: single 32-bit scale */
    CAN1->FFA1R &= ~1u;  /* bank 0 -> FIFO0 */
    CAN1->FB[0].FR1 = fr1;
    CAN1->FB[0].FR2 = fr2;
    CAN1->FA1R = 1u;
    CAN1->FMR &= ~CAN_FMR_FINIT;

    CAN1->IER = CAN_IER_FMPIE0 | CAN_IER_FOVIE0 | CAN_IER_TMEIE | CAN_IER_EWGIE |
                CAN_IER_EPVIE | CAN_IER_BOFIE | CAN_IER_ERRIE;
    /* RX first: the 3-deep FIFO must be drained before it overflows; the
     * SysTick (priority 4) only sets a flag. */
    nvic_set_priority(IRQ_CAN1_RX0, 1u);
    nvic_set_priority(IRQ_CAN1_SCE, 2u);
    nvic_set_priority(IRQ_CAN1_TX, 3u);
    nvic_enable_irq(IRQ_CAN1_RX0);
    nvic_enable_irq(IRQ_CAN1_SCE);
    nvic_enable_irq(IRQ_CAN1_TX);

    CAN1->MCR &= ~CAN_MCR_INRQ;
    if (!hw_wait(&CAN1->MSR, CAN_MSR_INAK, 0u, CAN_WAIT_POLLS)) {
        /* The controller joins by itself once it sees 11 recessive bits. */
        return CAN_INIT_LEAVE_TIMEOUT;
    }
    return CAN_OK;
}

void CAN1_RX0_IRQHandler(void);
void CAN1_RX0_IRQHandler(void)
{
    while ((CAN1->RF0R & CAN_RF0R_FMP0_MASK) != 0u) {
        bxcan_mailbox_words_t w;
        w.ir = CAN1->RX[0].RIR;
        w.dtr = CAN1->RX[0].RDTR;
        w.dlr = CAN1->RX[0].RDLR;
        w.dhr = CAN1->RX[0].RDHR;
        CAN1->RF0R = CAN_RF0R_RFOM0; /* release the FIFO output mailbox */
        can_frame_t f;
        if (bxcan_unpack_rx(&w, &f)) {
            (void)can_ring_push(rx_ring, &f); /* full: counted in ring->dropped */
        }
    }
    if ((CAN1->RF0R & CAN_RF0R_FOVR0) != 0u) {
        fifo_overruns = fifo_overruns + 1u; /* the hardware lost a frame */
        CAN1->RF0R = CAN_RF0R_FOVR0;        /* rc_w1 */
    }
}

/* Fill free mailboxes from the TX ring. Only ever runs in the TX interrupt. */
void CAN1_TX_IRQHandler(void);
void CAN1_TX_IRQHandler(void)
{
    const uint32_t tsr = CAN1->TSR;
    for (uint32_t m = 0u; m < 3u; m++) {
        const uint32_t rqcp = CAN_TSR_RQCP0 << (8u * m);
        if ((tsr & rqcp) != 0u && (tsr & (CAN_TSR_TXOK0 << (8u * m))) == 0u) {
            tx_errors = tx_errors + 1u; /* arbitration lost or error, per mailbox */
        }
    }
    CAN1->TSR = tsr & CAN_TSR_RQCP_ALL; /* clear the request-complete flags (rc_w1) */
    /* Mailboxes empty at the snapshot; one that empties later raises RQCP
     * and brings us back here. */
    can_frame_t f;
    for (uint32_t m = 0u; m < 3u; m++) {
        if ((tsr & (CAN_TSR_TME0 << m)) == 0u) {
            continue;
        }
        if (!can_ring_pop(tx_ring, &f)) {
            break;
        }
        bxcan_mailbox_words_t w;
        bxcan_pack_tx(&f, &w);
        CAN1->TX[m].TDTR = w.dtr;
        CAN1->TX[m].TDLR = w.dlr;
        CAN1->TX[m].TDHR = w.dhr;
        CAN1->TX[m].TIR = w.ir | CAN_TIR_TXRQ; /* last: hands the mailbox to the hardware */
    }
}

void CAN1_SCE_IRQHandler(void);
void CAN1_SCE_IRQHandler(void)
{
    const bool boff = (CAN1->ESR & CAN_ESR_BOFF) != 0u;
    if (boff && !last_bus_off) {
        bus_off_events = bus_off_events + 1u;
    }
    /* Entering bus-off again passes through the warning and passive states,
     * whose interrupts come here with BOFF clear and re-arm the edge. */
    last_bus_off = boff;
    CAN1->MSR = CAN_MSR_ERRI; /* rc_w1 */
}

bool can_send_frame(const can_frame_t *frame)
{
    if (tx_ring == NULL || !can_ring_push(tx_ring, frame)) {
        return false;
    }
    nvic_set_pending(IRQ_CAN1_TX);
    return true;
}

void can_get_health(can_health_t *out)
{
    const uint32_t dropped = (rx_ring != NULL ? rx_ring->dropped : 0u) + fifo_overruns;
    bxcan_health_from_esr(CAN1->ESR, bus_off_events, dropped, out);
}
