/* SPDX-License-Identifier: MIT */
/*
 * hw_misc.c - independent watchdog (RM0090 21), reset cause (7.3.21),
 * SysTick 1 kHz time base (Cortex-M4 generic user guide 4.4) and the DWT
 * cycle counter.
 */
#include "port_hw.h"
#include "port_logic.h"
#include "stm32f4_regs.h"

int iwdg_start(uint32_t timeout_ms)
{
    uint8_t pr;
    uint16_t rlr;
    if (iwdg_compute(BOARD_LSI_HZ, timeout_ms, &pr, &rlr) != 0) {
        return -1;
    }
    DBGMCU_APB1_FZ |= DBGMCU_APB1_FZ_IWDG_STOP; /* no reset while halted in a debugger */
    IWDG->KR = IWDG_KEY_ENABLE;                 /* starts the LSI and the counter */
    IWDG->KR = IWDG_KEY_ACCESS;
    IWDG->PR = pr;
    IWDG->RLR = rlr;
    /* PVU/RVU clear once the values reached the LSI domain (a few LSI
     * periods, <= 200 us); bounded wait. */
    if (!hw_wait(&IWDG->SR, IWDG_SR_PVU | IWDG_SR_RVU, 0u, 1000000u)) {
        return -2;
    }
    IWDG->KR = IWDG_KEY_REFRESH;
    return 0;
}

void iwdg_refresh(void) { IWDG->KR = IWDG_KEY_REFRESH; }

bool reset_was_watchdog(void)
{
    const bool wd = (RCC->CSR & RCC_CSR_IWDGRSTF) != 0u;
    RCC->CSR |= RCC_CSR_RMVF; /* clear the flags for the next reset */
    return wd;
}

static volatile uint32_t systick_count;

void SysTick_Handler(void);
void SysTick_Handler(void) { systick_count = systick_count + 1u; }

uint32_t systick_ticks(void) { return systick_count; }

void systick_start_1khz(uint32_t hclk_hz)
{
    SYSTICK->CTRL = 0u;
    SYSTICK->LOAD = hclk_hz / 1000u - 1u; /* 167999 at 168 MHz, fits 24 bits */
    SYSTICK->VAL = 0u;
    /* Priority 4 of 0..15 (SHPR3 bits 31:24): below the CAN interrupts. */
    SCB_SHPR3 = (SCB_SHPR3 & 0x00FFFFFFu) | (4u << (8u - NVIC_PRIO_BITS) << 24);
    SYSTICK->CTRL = SYSTICK_CTRL_CLKSOURCE | SYSTICK_CTRL_TICKINT | SYSTICK_CTRL_ENABLE;
}

void cycle_counter_start(void)
{
    DEMCR |= DEMCR_TRCENA;
    DWT_CYCCNT = 0u;
    DWT_CTRL |= DWT_CTRL_CYCCNTENA;
}

uint32_t cycle_counter_now(void) { return DWT_CYCCNT; }
