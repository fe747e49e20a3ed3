/* SPDX-License-Identifier: MIT */
/* test_port_bxcan_driver.c - the bxCAN driver (hw_bxcan.c) at register
 * level, compiled natively with PORT_REG_MOCK: CAN1 and RCC are structs in
 * RAM, the busy-waits and the NVIC are simulated here. Checks the RM0090
 * init sequence and values, the RX interrupt into the ring, the TX
 * mailboxes, bus-off counting and the health report; and the register
 * struct offsets of stm32f4_regs.h against RM0090's register maps. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <string.h>

#include "bxcan_calc.h"
#include "port_hw.h"
#include "stm32f4_regs.h"

rcc_regs_t mock_rcc;
can_regs_t mock_can1;

void CAN1_RX0_IRQHandler(void);
void CAN1_TX_IRQHandler(void);
void CAN1_SCE_IRQHandler(void);

static uint32_t irq_enabled, irq_pending;
static uint8_t irq_prio[32];
void nvic_enable_irq(uint32_t irq) { irq_enabled |= 1u << irq; }
void nvic_disable_irq(uint32_t irq) { irq_enabled &= ~(1u << irq); }
void nvic_set_pending(uint32_t irq) { irq_pending |= 1u << irq; }
void nvic_set_priority(uint32_t irq, uint32_t prio) { irq_prio[irq] = (uint8_t)prio; }

static unsigned alt_pins;
void gpio_alt(const board_pin_t *pin, uint32_t pull)
{
    /* CAN1 on PD0 (RX, pulled up) and PD1 (TX), AF9 */
    assert_int_equal(pin->port, GPIO_PORT_D);
    assert_int_equal(pin->af, 9);
    assert_int_equal(pull, pin->pin == 0u ? GPIO_PULL_UP : GPIO_PULL_NONE);
    alt_pins |= 1u << pin->pin;
}

/* The hardware's answer to each wait: entering init (INAK set, SLAK clear)
 * and leaving it (INAK clear) succeed unless the test says otherwise. */
static bool enter_ok, leave_ok;
static unsigned waits;
bool hw_wait(volatile uint32_t *reg, uint32_t mask, uint32_t value, uint32_t max_iterations)
{
    (void)max_iterations;
    assert_ptr_equal(reg, &mock_can1.MSR);
    waits++;
    if (mask == (CAN_MSR_INAK | CAN_MSR_SLAK)) {
        assert_int_equal(value, CAN_MSR_INAK);
        assert_true((mock_can1.MCR & CAN_MCR_INRQ) && !(mock_can1.MCR & CAN_MCR_SLEEP));
        mock_can1.MSR = enter_ok ? CAN_MSR_INAK : CAN_MSR_SLAK;
        return enter_ok;
    }
    assert_int_equal(mask, CAN_MSR_INAK);
    assert_int_equal(value, 0u);
    assert_false(mock_can1.MCR & CAN_MCR_INRQ); /* leave requested first */
    mock_can1.MSR = leave_ok ? 0u : CAN_MSR_INAK;
    return leave_ok;
}

static can_ring_t rx, tx;

static int setup(void **state)
{
    (void)state;
    memset(&mock_rcc, 0, sizeof mock_rcc);
    memset(&mock_can1, 0, sizeof mock_can1);
    mock_can1.MCR = 0x00010002u; /* reset value: SLEEP, DBF */
    mock_can1.FMR = 0x2A1C0E01u;
    irq_enabled = irq_pending = 0u;
    memset(irq_prio, 0, sizeof irq_prio);
    alt_pins = 0u;
    waits = 0u;
    enter_ok = leave_ok = true;
    return 0;
}

static void test_register_offsets_match_rm0090(void **state)
{
    (void)state;
    assert_int_equal(offsetof(can_regs_t, BTR), 0x01C);
    assert_int_equal(offsetof(can_regs_t, TX), 0x180);
    assert_int_equal(offsetof(can_regs_t, RX), 0x1B0);
    assert_int_equal(offsetof(can_regs_t, FMR), 0x200);
    assert_int_equal(offsetof(can_regs_t, FS1R), 0x20C);
    assert_int_equal(offsetof(can_regs_t, FFA1R), 0x214);
    assert_int_equal(offsetof(can_regs_t, FA1R), 0x21C);
    assert_int_equal(offsetof(can_regs_t, FB), 0x240);
    assert_int_equal(sizeof(can_regs_t), 0x240 + 28 * 8);
    assert_int_equal(offsetof(rcc_regs_t, APB1RSTR), 0x20);
    assert_int_equal(offsetof(rcc_regs_t, AHB1ENR), 0x30);
    assert_int_equal(offsetof(rcc_regs_t, APB1ENR), 0x40);
    assert_int_equal(offsetof(rcc_regs_t, APB2ENR), 0x44);
    assert_int_equal(offsetof(rcc_regs_t, CSR), 0x74);
    assert_int_equal(offsetof(tim_regs_t, CNT), 0x24);
    assert_int_equal(offsetof(tim_regs_t, CCR), 0x34);
    assert_int_equal(offsetof(tim_regs_t, BDTR), 0x44);
    assert_int_equal(offsetof(gpio_regs_t, BSRR), 0x18);
    assert_int_equal(offsetof(gpio_regs_t, AFR), 0x20);
    assert_int_equal(offsetof(usart_regs_t, BRR), 0x08);
    assert_int_equal(offsetof(usart_regs_t, CR1), 0x0C);
    assert_int_equal(offsetof(iwdg_regs_t, SR), 0x0C);
    assert_int_equal(offsetof(flash_regs_t, CR), 0x10);
}

static void test_init_programs_timing_filter_interrupts_and_leaves_init_mode(void **state)
{
    (void)state;
    assert_int_equal(can_init(42000000u, 500000u, 3u, &rx, &tx), CAN_OK);
    assert_true(mock_rcc.APB1ENR & RCC_APB1ENR_CAN1EN);
    assert_false(mock_rcc.APB1RSTR & RCC_APB1RSTR_CAN1RST); /* reset pulse released */
    assert_int_equal(alt_pins, 3u);
    assert_int_equal(waits, 2u);
    assert_int_equal(mock_can1.BTR, 0x011A0005u);
    assert_int_equal(can_timing_btr(), 0x011A0005u);
    assert_int_equal(mock_can1.MCR, CAN_MCR_ABOM | CAN_MCR_TXFP | CAN_MCR_DBF);
    /* filter bank 0: 32-bit mask mode, FIFO0, active, node 3's ids */
    uint32_t fr1, fr2;
    bxcan_filter_mask32_for_node(3u, &fr1, &fr2);
    assert_int_equal(mock_can1.FB[0].FR1, fr1);
    assert_int_equal(mock_can1.FB[0].FR2, fr2);
    assert_int_equal(mock_can1.FM1R & 1u, 0u);
    assert_int_equal(mock_can1.FS1R & 1u, 1u);
    assert_int_equal(mock_can1.FFA1R & 1u, 0u);
    assert_int_equal(mock_can1.FA1R, 1u);
    assert_int_equal(mock_can1.FMR, 14u << 8); /* FINIT clear, CAN2 from bank 14 */
    assert_int_equal(mock_can1.IER, CAN_IER_FMPIE0 | CAN_IER_FOVIE0 | CAN_IER_TMEIE | CAN_IER_EWGIE |
                                        CAN_IER_EPVIE | CAN_IER_BOFIE | CAN_IER_ERRIE);
    assert_int_equal(irq_enabled, (1u << IRQ_CAN1_TX) | (1u << IRQ_CAN1_RX0) | (1u << IRQ_CAN1_SCE));
    assert_true(irq_prio[IRQ_CAN1_RX0] < irq_prio[IRQ_CAN1_SCE]);
    assert_true(irq_prio[IRQ_CAN1_SCE] < irq_prio[IRQ_CAN1_TX]);
}

static void test_init_reports_each_failure(void **state)
{
    (void)state;
    assert_int_equal(can_init(42000000u, 33333u, 0u, &rx, &tx), CAN_BAD_BITRATE);
    assert_int_equal(waits, 0u); /* nothing touched */
    enter_ok = false;
    assert_int_equal(can_init(42000000u, 500000u, 0u, &rx, &tx), CAN_INIT_ENTER_TIMEOUT);
    assert_int_equal(irq_enabled, 0u);
    enter_ok = true;
    leave_ok = false;
    assert_int_equal(can_init(42000000u, 500000u, 0u, &rx, &tx), CAN_INIT_LEAVE_TIMEOUT);
}

static void put_rx(uint32_t rir, uint32_t dlc, uint32_t lo, uint32_t hi)
{
    mock_can1.RX[0].RIR = rir;
    mock_can1.RX[0].RDTR = dlc;
    mock_can1.RX[0].RDLR = lo;
    mock_can1.RX[0].RDHR = hi;
    mock_can1.RF0R = 1u; /* FMP0 = 1 */
}

static void test_rx_interrupt_moves_frames_into_the_ring_and_releases_the_fifo(void **state)
{
    (void)state;
    assert_int_equal(can_init(42000000u, 500000u, 3u, &rx, &tx), CAN_OK);
    put_rx(0x61u << 21, 2u, 0x0201u, 0u);
    CAN1_RX0_IRQHandler();
    assert_int_equal(mock_can1.RF0R, CAN_RF0R_RFOM0); /* released */
    put_rx((0x61u << 21) | (1u << 2), 8u, 0u, 0u); /* extended: dropped silently */
    CAN1_RX0_IRQHandler();
    assert_int_equal(can_ring_count(&rx), 1u);
    can_frame_t f;
    assert_true(can_ring_pop(&rx, &f));
    assert_int_equal(f.id, 0x61u);
    assert_int_equal(f.dlc, 2u);
    assert_int_equal(f.data[0], 1u);
    assert_int_equal(f.data[1], 2u);
    /* a full ring and a hardware overrun both count as dropped */
    for (unsigned i = 0; i < CAN_RING_CAPACITY + 2u; i++) {
        put_rx(0x62u << 21, 1u, i, 0u);
        CAN1_RX0_IRQHandler();
    }
    mock_can1.RF0R = CAN_RF0R_FOVR0;
    CAN1_RX0_IRQHandler();
    can_health_t h;
    can_get_health(&h);
    assert_int_equal(h.rx_dropped, 3u);
}

static void test_tx_fills_free_mailboxes_in_order_and_refills_on_completion(void **state)
{
    (void)state;
    assert_int_equal(can_init(42000000u, 500000u, 3u, &rx, &tx), CAN_OK);
    for (uint8_t i = 0; i < 5u; i++) {
        can_frame_t f = {(uint16_t)(0x70u + i), 1u, {i, 0, 0, 0, 0, 0, 0, 0}};
        assert_true(can_send_frame(&f));
    }
    assert_true(irq_pending & (1u << IRQ_CAN1_TX)); /* the TX interrupt does the work */
    mock_can1.TSR = CAN_TSR_TME_ALL;                 /* three empty mailboxes */
    CAN1_TX_IRQHandler();
    for (unsigned m = 0; m < 3u; m++) {
        assert_int_equal(mock_can1.TX[m].TIR, ((0x70u + m) << 21) | CAN_TIR_TXRQ);
        assert_int_equal(mock_can1.TX[m].TDTR, 1u);
        assert_int_equal(mock_can1.TX[m].TDLR, m);
    }
    assert_int_equal(can_ring_count(&tx), 2u);
    /* mailbox 1 completed OK: request-complete flag cleared, refilled */
    mock_can1.TSR = (CAN_TSR_TME0 << 1) | (CAN_TSR_RQCP0 << 8) | (CAN_TSR_TXOK0 << 8);
    CAN1_TX_IRQHandler();
    assert_int_equal(mock_can1.TX[1].TIR, (0x73u << 21) | CAN_TIR_TXRQ);
    assert_int_equal(can_ring_count(&tx), 1u);
}

static void test_sce_counts_each_bus_off_entry_once_and_health_reads_esr(void **state)
{
    (void)state;
    assert_int_equal(can_init(42000000u, 500000u, 3u, &rx, &tx), CAN_OK);
    can_health_t h;
    mock_can1.ESR = (96u << 16) | CAN_ESR_EWGF;         /* warning */
    CAN1_SCE_IRQHandler();
    mock_can1.ESR = (255u << 16) | CAN_ESR_BOFF | CAN_ESR_EPVF | CAN_ESR_EWGF;
    CAN1_SCE_IRQHandler();
    CAN1_SCE_IRQHandler(); /* a second interrupt while still bus-off */
    assert_int_equal(mock_can1.MSR, CAN_MSR_ERRI); /* flag cleared by writing 1 */
    can_get_health(&h);
    assert_true(h.bus_off);
    assert_int_equal(h.bus_off_count, 1u);
    assert_int_equal(h.tx_error_count, 255u);
    mock_can1.ESR = (130u << 16) | CAN_ESR_EPVF;        /* recovered, then passive again */
    CAN1_SCE_IRQHandler();
    mock_can1.ESR = CAN_ESR_BOFF;
    CAN1_SCE_IRQHandler();
    can_get_health(&h);
    assert_int_equal(h.bus_off_count, 2u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_register_offsets_match_rm0090),
        cmocka_unit_test_setup(test_init_programs_timing_filter_interrupts_and_leaves_init_mode, setup),
        cmocka_unit_test_setup(test_init_reports_each_failure, setup),
        cmocka_unit_test_setup(test_rx_interrupt_moves_frames_into_the_ring_and_releases_the_fifo, setup),
        cmocka_unit_test_setup(test_tx_fills_free_mailboxes_in_order_and_refills_on_completion, setup),
        cmocka_unit_test_setup(test_sce_counts_each_bus_off_entry_once_and_health_reads_esr, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
