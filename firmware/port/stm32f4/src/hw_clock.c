/* SPDX-License-Identifier: MIT */
/*
 * hw_clock.c - clock tree HSE 8 MHz -> PLL -> 168 MHz (RM0090 6.3.2, 7.3),
 * with a bounded wait on every ready flag. If the crystal does not start, the
 * PLL runs from the HSI with the same output frequencies (the CAN bit rate is
 * then only as good as the HSI's +-1 %, which is why it is reported); if the
 * PLL or the switch fails, everything stays on the 16 MHz HSI and the
 * peripherals are configured from the frequencies actually in use.
 */
#include "port_hw.h"
#include "stm32f4_regs.h"

/* Each poll is >= 4 core cycles; at the 16 MHz reset clock 200000 polls are
 * >= 50 ms, far beyond the HSE's 2 ms and the PLL's 0.1 ms start-up. */
#define CLOCK_WAIT_POLLS 200000u

bool hw_wait(volatile uint32_t *reg, uint32_t mask, uint32_t value, uint32_t max_iterations)
{
    for (uint32_t i = 0u; i < max_iterations; i++) {
        if ((*reg & mask) == value) {
            return true;
        }
    }
    return (*reg & mask) == value;
}

void clock_reset_values(clock_tree_t *out)
{
    out->sysclk_hz = BOARD_HSI_HZ;
    out->hclk_hz = BOARD_HSI_HZ;
    out->pclk1_hz = BOARD_HSI_HZ;
    out->pclk2_hz = BOARD_HSI_HZ;
    out->tim_apb1_hz = BOARD_HSI_HZ;
    out->tim_apb2_hz = BOARD_HSI_HZ;
    out->status = CLOCK_NOT_CONFIGURED;
}

static void stay_on_hsi(clock_tree_t *out, clock_status_t why)
{
    RCC->CFGR = (RCC->CFGR & ~RCC_CFGR_SW_MASK) | RCC_CFGR_SW_HSI;
    clock_reset_values(out);
    out->status = why;
}

clock_status_t clock_init(clock_tree_t *out)
{
    clock_status_t status = CLOCK_OK;
    /* Voltage scale 1 is needed above 144 MHz (RM0090 5.1.4). */
    RCC->APB1ENR |= RCC_APB1ENR_PWREN;
    (void)RCC->APB1ENR; /* read back: the enable takes effect before PWR is touched */
    PWR->CR |= PWR_CR_VOS;

    uint32_t pll_m = BOARD_PLL_M;
    uint32_t pll_src = RCC_PLLCFGR_PLLSRC_HSE;
    RCC->CR |= RCC_CR_HSEON;
    if (!hw_wait(&RCC->CR, RCC_CR_HSERDY, RCC_CR_HSERDY, CLOCK_WAIT_POLLS)) {
        RCC->CR &= ~RCC_CR_HSEON;
        status = CLOCK_HSE_TIMEOUT;
        pll_m = BOARD_HSI_HZ / 1000000u; /* VCO input 1 MHz from the HSI */
        pll_src = 0u;
    }

    /* The PLL may only be configured while it is off. */
    RCC->CR &= ~RCC_CR_PLLON;
    if (!hw_wait(&RCC->CR, RCC_CR_PLLRDY, 0u, CLOCK_WAIT_POLLS)) {
        stay_on_hsi(out, CLOCK_PLL_TIMEOUT);
        return out->status;
    }
    RCC->PLLCFGR = (RCC->PLLCFGR & RCC_PLLCFGR_RESERVED) | (pll_m << RCC_PLLCFGR_PLLM_POS) | (BOARD_PLL_N << RCC_PLLCFGR_PLLN_POS) |
                   (((BOARD_PLL_P_DIV / 2u) - 1u) << RCC_PLLCFGR_PLLP_POS) | pll_src |
                   (BOARD_PLL_Q << RCC_PLLCFGR_PLLQ_POS);
    RCC->CR |= RCC_CR_PLLON;
    if (!hw_wait(&RCC->CR, RCC_CR_PLLRDY, RCC_CR_PLLRDY, CLOCK_WAIT_POLLS)) {
        stay_on_hsi(out, CLOCK_PLL_TIMEOUT);
        return out->status;
    }

    /* Wait states before the clock goes up (RM0090 3.5.1), checked by reading
     * back; prefetch and both caches on. */
    FLASH_IF->ACR = BOARD_FLASH_LATENCY | FLASH_ACR_PRFTEN | FLASH_ACR_ICEN | FLASH_ACR_DCEN;
    if ((FLASH_IF->ACR & FLASH_ACR_LATENCY_MASK) != BOARD_FLASH_LATENCY) {
        stay_on_hsi(out, CLOCK_SWITCH_TIMEOUT);
        return out->status;
    }
    /* AHB /1, APB1 /4 (42 MHz max), APB2 /2 (84 MHz max), then switch. */
    RCC->CFGR = RCC_CFGR_HPRE_DIV1 | (RCC_CFGR_PPRE_DIV4 << RCC_CFGR_PPRE1_POS) |
                (RCC_CFGR_PPRE_DIV2 << RCC_CFGR_PPRE2_POS) | RCC_CFGR_SW_PLL;
    if (!hw_wait(&RCC->CFGR, RCC_CFGR_SWS_MASK, RCC_CFGR_SWS_PLL, CLOCK_WAIT_POLLS)) {
        stay_on_hsi(out, CLOCK_SWITCH_TIMEOUT);
        return out->status;
    }

    const uint32_t vco_in = (status == CLOCK_OK ? BOARD_HSE_HZ : BOARD_HSI_HZ) / pll_m;
    out->sysclk_hz = vco_in * BOARD_PLL_N / BOARD_PLL_P_DIV;
    out->hclk_hz = out->sysclk_hz;
    out->pclk1_hz = out->hclk_hz / 4u;
    out->pclk2_hz = out->hclk_hz / 2u;
    out->tim_apb1_hz = 2u * out->pclk1_hz; /* RM0090 fig. 21: x2 when APBx prescaler != 1 */
    out->tim_apb2_hz = 2u * out->pclk2_hz;
    out->status = status;
    return status;
}
