/* SPDX-License-Identifier: MIT */
/*
 * stm32f4_regs.h - the registers this port uses on an STM32F405/407, written
 * from ST's reference manual RM0090 (rev. 19) and the Cortex-M4 generic user
 * guide (ARM DUI 0553). No vendor HAL or CMSIS package is used: none is
 * available from the package registries this project may reach.
 *
 * Only what the port needs is defined. Every peripheral is a struct of
 * volatile uint32_t laid out at the offsets of its RM0090 register map (the
 * section is named at each struct); _Static_assert is C11, so the offsets are
 * checked with offsetof by tests/c/port_stm32f4/test_port_bxcan_driver.c.
 *
 * This header is the only file besides board.h that knows the chip; the pure
 * logic files (ring, bit timing, filters, encoder extension, ...) include
 * none of it and are unit-tested natively.
 */
#ifndef SWIPENAV_STM32F4_REGS_H
#define SWIPENAV_STM32F4_REGS_H

#include <stdint.h>

#define REG32(addr) (*(volatile uint32_t *)(uintptr_t)(addr))

/* ------------------------------------------------------------ memory map */
#define FLASH_BASE_ADDR   0x08000000u
#define SRAM1_BASE_ADDR   0x20000000u
#define APB1_BASE         0x40000000u
#define APB2_BASE         0x40010000u
#define AHB1_BASE         0x40020000u

/* ------------------------------------------------- RCC (RM0090 sect. 7.3) */
typedef struct {
    volatile uint32_t CR;        /* 0x00 */
    volatile uint32_t PLLCFGR;   /* 0x04 */
    volatile uint32_t CFGR;      /* 0x08 */
    volatile uint32_t CIR;       /* 0x0C */
    volatile uint32_t AHB1RSTR;  /* 0x10 */
    volatile uint32_t AHB2RSTR;  /* 0x14 */
    volatile uint32_t AHB3RSTR;  /* 0x18 */
    uint32_t reserved0;          /* 0x1C */
    volatile uint32_t APB1RSTR;  /* 0x20 */
    volatile uint32_t APB2RSTR;  /* 0x24 */
    uint32_t reserved1[2];       /* 0x28 */
    volatile uint32_t AHB1ENR;   /* 0x30 */
    volatile uint32_t AHB2ENR;   /* 0x34 */
    volatile uint32_t AHB3ENR;   /* 0x38 */
    uint32_t reserved2;          /* 0x3C */
    volatile uint32_t APB1ENR;   /* 0x40 */
    volatile uint32_t APB2ENR;   /* 0x44 */
    uint32_t reserved3[10];      /* 0x48 .. 0x6C */
    volatile uint32_t BDCR;      /* 0x70 */
    volatile uint32_t CSR;       /* 0x74 */
} rcc_regs_t;
#define RCC ((rcc_regs_t *)(uintptr_t)0x40023800u)

#define RCC_CR_HSION        (1u << 0)
#define RCC_CR_HSIRDY       (1u << 1)
#define RCC_CR_HSEON        (1u << 16)
#define RCC_CR_HSERDY       (1u << 17)
#define RCC_CR_HSEBYP       (1u << 18)
#define RCC_CR_CSSON        (1u << 19)
#define RCC_CR_PLLON        (1u << 24)
#define RCC_CR_PLLRDY       (1u << 25)

#define RCC_PLLCFGR_PLLM_POS   0u   /* 6 bits, 2..63 */
#define RCC_PLLCFGR_PLLN_POS   6u   /* 9 bits, 50..432 */
#define RCC_PLLCFGR_PLLP_POS   16u  /* 2 bits: 0 -> /2, 1 -> /4, 2 -> /6, 3 -> /8 */
#define RCC_PLLCFGR_PLLSRC_HSE (1u << 22)
#define RCC_PLLCFGR_PLLQ_POS   24u  /* 4 bits, 2..15 */
#define RCC_PLLCFGR_RESERVED   0xF0BC8000u /* bits 31:28, 23, 21:18, 15: keep at reset value */

#define RCC_CFGR_SW_MASK     (3u << 0)
#define RCC_CFGR_SW_HSI      (0u << 0)
#define RCC_CFGR_SW_PLL      (2u << 0)
#define RCC_CFGR_SWS_MASK    (3u << 2)
#define RCC_CFGR_SWS_PLL     (2u << 2)
#define RCC_CFGR_HPRE_DIV1   (0u << 4)
#define RCC_CFGR_PPRE1_POS   10u
#define RCC_CFGR_PPRE2_POS   13u
#define RCC_CFGR_PPRE_DIV2   4u     /* 0b100 */
#define RCC_CFGR_PPRE_DIV4   5u     /* 0b101 */

#define RCC_AHB1ENR_GPIOAEN  (1u << 0)
#define RCC_AHB1ENR_GPIOBEN  (1u << 1)
#define RCC_AHB1ENR_GPIOCEN  (1u << 2)
#define RCC_AHB1ENR_GPIODEN  (1u << 3)
#define RCC_AHB1ENR_GPIOEEN  (1u << 4)

#define RCC_APB1ENR_TIM2EN   (1u << 0)
#define RCC_APB1ENR_TIM3EN   (1u << 1)
#define RCC_APB1ENR_TIM4EN   (1u << 2)
#define RCC_APB1ENR_USART2EN (1u << 17)
#define RCC_APB1ENR_CAN1EN   (1u << 25)
#define RCC_APB1ENR_PWREN    (1u << 28)
#define RCC_APB1RSTR_CAN1RST (1u << 25)

#define RCC_APB2ENR_TIM1EN   (1u << 0)
#define RCC_APB2ENR_TIM8EN   (1u << 1)

#define RCC_CSR_LSION        (1u << 0)
#define RCC_CSR_LSIRDY       (1u << 1)
#define RCC_CSR_RMVF         (1u << 24)
#define RCC_CSR_IWDGRSTF     (1u << 29)

/* ------------------------------------- FLASH interface (RM0090 sect. 3.9) */
typedef struct {
    volatile uint32_t ACR;       /* 0x00 */
    volatile uint32_t KEYR;      /* 0x04 */
    volatile uint32_t OPTKEYR;   /* 0x08 */
    volatile uint32_t SR;        /* 0x0C */
    volatile uint32_t CR;        /* 0x10 */
    volatile uint32_t OPTCR;     /* 0x14 */
} flash_regs_t;
#define FLASH_IF ((flash_regs_t *)(uintptr_t)0x40023C00u)
#define FLASH_ACR_LATENCY_MASK 0xFu
#define FLASH_ACR_PRFTEN     (1u << 8)
#define FLASH_ACR_ICEN       (1u << 9)
#define FLASH_ACR_DCEN       (1u << 10)
#define FLASH_ACR_ICRST      (1u << 11)  /* write only while ICEN = 0 */
#define FLASH_ACR_DCRST      (1u << 12)  /* write only while DCEN = 0 */
/* FLASH_KEYR (3.9.2): KEY1 then KEY2 unlocks FLASH_CR; a wrong write locks
 * it until the next reset (3.6.1). */
#define FLASH_KEY1           0x45670123u
#define FLASH_KEY2           0xCDEF89ABu
/* FLASH_SR (3.9.4): the error flags are cleared by writing 1 */
#define FLASH_SR_EOP         (1u << 0)
#define FLASH_SR_OPERR       (1u << 1)
#define FLASH_SR_WRPERR      (1u << 4)   /* write-protected sector */
#define FLASH_SR_PGAERR      (1u << 5)   /* misaligned */
#define FLASH_SR_PGPERR      (1u << 6)   /* access size != PSIZE */
#define FLASH_SR_PGSERR      (1u << 7)   /* sequence error */
#define FLASH_SR_BSY         (1u << 16)
#define FLASH_SR_ERRORS      (FLASH_SR_OPERR | FLASH_SR_WRPERR | FLASH_SR_PGAERR | FLASH_SR_PGPERR | FLASH_SR_PGSERR)
/* FLASH_CR (3.9.5) */
#define FLASH_CR_PG          (1u << 0)
#define FLASH_CR_SER         (1u << 1)
#define FLASH_CR_SNB_POS     3u          /* 4 bits: sector 0..11 */
#define FLASH_CR_PSIZE_X32   (2u << 8)   /* 32-bit parallelism: 2.7..3.6 V (3.6.2) */
#define FLASH_CR_STRT        (1u << 16)
#define FLASH_CR_LOCK        (1u << 31)

/* ------------------------------------------------- PWR (RM0090 sect. 5.4) */
typedef struct {
    volatile uint32_t CR;        /* 0x00 */
    volatile uint32_t CSR;       /* 0x04 */
} pwr_regs_t;
#define PWR ((pwr_regs_t *)(uintptr_t)0x40007000u)
#define PWR_CR_VOS           (1u << 14)  /* F405/407: 1 = scale 1 (168 MHz) */

/* ------------------------------------------------ GPIO (RM0090 sect. 8.4) */
typedef struct {
    volatile uint32_t MODER;     /* 0x00: 2 bits per pin */
    volatile uint32_t OTYPER;    /* 0x04 */
    volatile uint32_t OSPEEDR;   /* 0x08 */
    volatile uint32_t PUPDR;     /* 0x0C */
    volatile uint32_t IDR;       /* 0x10 */
    volatile uint32_t ODR;       /* 0x14 */
    volatile uint32_t BSRR;      /* 0x18: low half sets, high half resets */
    volatile uint32_t LCKR;      /* 0x1C */
    volatile uint32_t AFR[2];    /* 0x20 AFRL, 0x24 AFRH: 4 bits per pin */
} gpio_regs_t;
#define GPIO_PORT(n) ((gpio_regs_t *)(uintptr_t)(AHB1_BASE + 0x400u * (uint32_t)(n)))
#define GPIO_PORT_A 0u
#define GPIO_PORT_B 1u
#define GPIO_PORT_C 2u
#define GPIO_PORT_D 3u
#define GPIO_PORT_E 4u
#define GPIO_MODE_INPUT  0u
#define GPIO_MODE_OUTPUT 1u
#define GPIO_MODE_AF     2u
#define GPIO_MODE_ANALOG 3u
#define GPIO_PULL_NONE   0u
#define GPIO_PULL_UP     1u
#define GPIO_PULL_DOWN   2u
#define GPIO_SPEED_HIGH  2u

/* ------------------------------- TIM1/8 and TIM2..5 (RM0090 17.4, 18.4) */
typedef struct {
    volatile uint32_t CR1;       /* 0x00 */
    volatile uint32_t CR2;       /* 0x04 */
    volatile uint32_t SMCR;      /* 0x08 */
    volatile uint32_t DIER;      /* 0x0C */
    volatile uint32_t SR;        /* 0x10 */
    volatile uint32_t EGR;       /* 0x14 */
    volatile uint32_t CCMR1;     /* 0x18 */
    volatile uint32_t CCMR2;     /* 0x1C */
    volatile uint32_t CCER;      /* 0x20 */
    volatile uint32_t CNT;       /* 0x24 */
    volatile uint32_t PSC;       /* 0x28 */
    volatile uint32_t ARR;       /* 0x2C */
    volatile uint32_t RCR;       /* 0x30: TIM1/8 only */
    volatile uint32_t CCR[4];    /* 0x34 .. 0x40 */
    volatile uint32_t BDTR;      /* 0x44: TIM1/8 only */
    volatile uint32_t DCR;       /* 0x48 */
    volatile uint32_t DMAR;      /* 0x4C */
} tim_regs_t;
#define TIM1 ((tim_regs_t *)(uintptr_t)0x40010000u)
#define TIM8 ((tim_regs_t *)(uintptr_t)0x40010400u)
#define TIM2 ((tim_regs_t *)(uintptr_t)0x40000000u)
#define TIM3 ((tim_regs_t *)(uintptr_t)0x40000400u)
#define TIM4 ((tim_regs_t *)(uintptr_t)0x40000800u)

#define TIM_CR1_CEN          (1u << 0)
#define TIM_CR1_ARPE         (1u << 7)
#define TIM_EGR_UG           (1u << 0)
#define TIM_SMCR_SMS_ENC3    3u          /* encoder mode 3: count on TI1 and TI2 edges (x4) */
#define TIM_CCMR1_CC1S_TI1   (1u << 0)   /* CC1 input, IC1 on TI1 */
#define TIM_CCMR1_CC2S_TI2   (1u << 8)   /* CC2 input, IC2 on TI2 */
#define TIM_CCMR1_IC1F_POS   4u
#define TIM_CCMR1_IC2F_POS   12u
#define TIM_CCMR1_OC1M_PWM1  (6u << 4)
#define TIM_CCMR1_OC1PE      (1u << 3)
#define TIM_CCMR1_OC2M_PWM1  (6u << 12)
#define TIM_CCMR1_OC2PE      (1u << 11)
#define TIM_CCER_CC1E        (1u << 0)
#define TIM_CCER_CC1P        (1u << 1)
#define TIM_CCER_CC2E        (1u << 4)
#define TIM_CCER_CC2P        (1u << 5)
#define TIM_BDTR_MOE         (1u << 15)

/* ----------------------------------------------- USART (RM0090 sect. 30.6) */
typedef struct {
    volatile uint32_t SR;        /* 0x00 */
    volatile uint32_t DR;        /* 0x04 */
    volatile uint32_t BRR;       /* 0x08 */
    volatile uint32_t CR1;       /* 0x0C */
    volatile uint32_t CR2;       /* 0x10 */
    volatile uint32_t CR3;       /* 0x14 */
    volatile uint32_t GTPR;      /* 0x18 */
} usart_regs_t;
#define USART1 ((usart_regs_t *)(uintptr_t)0x40011000u)
#define USART2 ((usart_regs_t *)(uintptr_t)0x40004400u)
#define USART_SR_TC          (1u << 6)
#define USART_SR_TXE         (1u << 7)
#define USART_CR1_RE         (1u << 2)
#define USART_CR1_TE         (1u << 3)
#define USART_CR1_UE         (1u << 13)

/* ------------------------------------------------ IWDG (RM0090 sect. 21.4) */
typedef struct {
    volatile uint32_t KR;        /* 0x00 */
    volatile uint32_t PR;        /* 0x04 */
    volatile uint32_t RLR;       /* 0x08 */
    volatile uint32_t SR;        /* 0x0C */
} iwdg_regs_t;
#define IWDG ((iwdg_regs_t *)(uintptr_t)0x40003000u)
#define IWDG_KEY_ENABLE  0xCCCCu
#define IWDG_KEY_ACCESS  0x5555u
#define IWDG_KEY_REFRESH 0xAAAAu
#define IWDG_SR_PVU      (1u << 0)
#define IWDG_SR_RVU      (1u << 1)

/* ----------------------------------------------- bxCAN (RM0090 sect. 32.9) */
typedef struct {
    volatile uint32_t TIR;       /* identifier, TXRQ */
    volatile uint32_t TDTR;      /* DLC, time */
    volatile uint32_t TDLR;      /* data bytes 0..3 */
    volatile uint32_t TDHR;      /* data bytes 4..7 */
} can_tx_mailbox_t;
typedef struct {
    volatile uint32_t RIR;
    volatile uint32_t RDTR;
    volatile uint32_t RDLR;
    volatile uint32_t RDHR;
} can_rx_mailbox_t;
typedef struct {
    volatile uint32_t FR1;
    volatile uint32_t FR2;
} can_filter_bank_t;
typedef struct {
    volatile uint32_t MCR;       /* 0x000 */
    volatile uint32_t MSR;       /* 0x004 */
    volatile uint32_t TSR;       /* 0x008 */
    volatile uint32_t RF0R;      /* 0x00C */
    volatile uint32_t RF1R;      /* 0x010 */
    volatile uint32_t IER;       /* 0x014 */
    volatile uint32_t ESR;       /* 0x018 */
    volatile uint32_t BTR;       /* 0x01C */
    uint32_t reserved0[88];      /* 0x020 .. 0x17F */
    can_tx_mailbox_t TX[3];      /* 0x180 */
    can_rx_mailbox_t RX[2];      /* 0x1B0: FIFO0, FIFO1 */
    uint32_t reserved1[12];      /* 0x1D0 .. 0x1FF */
    volatile uint32_t FMR;       /* 0x200 */
    volatile uint32_t FM1R;      /* 0x204 */
    uint32_t reserved2;          /* 0x208 */
    volatile uint32_t FS1R;      /* 0x20C */
    uint32_t reserved3;          /* 0x210 */
    volatile uint32_t FFA1R;     /* 0x214 */
    uint32_t reserved4;          /* 0x218 */
    volatile uint32_t FA1R;      /* 0x21C */
    uint32_t reserved5[8];       /* 0x220 .. 0x23F */
    can_filter_bank_t FB[28];    /* 0x240 */
} can_regs_t;
#define CAN1 ((can_regs_t *)(uintptr_t)0x40006400u)

#define CAN_MCR_INRQ         (1u << 0)
#define CAN_MCR_SLEEP        (1u << 1)
#define CAN_MCR_TXFP         (1u << 2)   /* TX order by request, not by id */
#define CAN_MCR_RFLM         (1u << 3)
#define CAN_MCR_NART         (1u << 4)
#define CAN_MCR_AWUM         (1u << 5)
#define CAN_MCR_ABOM         (1u << 6)   /* automatic bus-off recovery */
#define CAN_MCR_TTCM         (1u << 7)
#define CAN_MCR_RESET        (1u << 15)
#define CAN_MCR_DBF          (1u << 16)  /* freeze during debug */
#define CAN_MSR_INAK         (1u << 0)
#define CAN_MSR_SLAK         (1u << 1)
#define CAN_MSR_ERRI         (1u << 2)
#define CAN_TSR_RQCP0        (1u << 0)
#define CAN_TSR_TXOK0        (1u << 1)
#define CAN_TSR_ALST0        (1u << 2)
#define CAN_TSR_TERR0        (1u << 3)
#define CAN_TSR_RQCP_ALL     ((1u << 0) | (1u << 8) | (1u << 16))
#define CAN_TSR_TME0         (1u << 26)
#define CAN_TSR_TME_ALL      (7u << 26)
#define CAN_RF0R_FMP0_MASK   3u
#define CAN_RF0R_FULL0       (1u << 3)
#define CAN_RF0R_FOVR0       (1u << 4)
#define CAN_RF0R_RFOM0       (1u << 5)
#define CAN_IER_TMEIE        (1u << 0)
#define CAN_IER_FMPIE0       (1u << 1)
#define CAN_IER_FOVIE0       (1u << 3)
#define CAN_IER_EWGIE        (1u << 8)
#define CAN_IER_EPVIE        (1u << 9)
#define CAN_IER_BOFIE        (1u << 10)
#define CAN_IER_ERRIE        (1u << 15)
#define CAN_ESR_EWGF         (1u << 0)
#define CAN_ESR_EPVF         (1u << 1)
#define CAN_ESR_BOFF         (1u << 2)
#define CAN_ESR_TEC_POS      16u
#define CAN_ESR_REC_POS      24u
#define CAN_BTR_LBKM         (1u << 30)
#define CAN_BTR_SILM         (1u << 31)
#define CAN_TIR_TXRQ         (1u << 0)
#define CAN_FMR_FINIT        (1u << 0)
#define CAN_FMR_CAN2SB_POS   8u

/* ------------------------------------------- DBGMCU (RM0090 sect. 38.16) */
#define DBGMCU_APB1_FZ REG32(0xE0042008u)
#define DBGMCU_APB1_FZ_IWDG_STOP (1u << 12)

/* --------------------------------------------------- Cortex-M4 core */
typedef struct {
    volatile uint32_t CTRL;      /* 0xE000E010 */
    volatile uint32_t LOAD;
    volatile uint32_t VAL;
    volatile uint32_t CALIB;
} systick_regs_t;
#define SYSTICK ((systick_regs_t *)(uintptr_t)0xE000E010u)
#define SYSTICK_CTRL_ENABLE    (1u << 0)
#define SYSTICK_CTRL_TICKINT   (1u << 1)
#define SYSTICK_CTRL_CLKSOURCE (1u << 2)  /* 1 = processor clock */

#define NVIC_ISER(n)   REG32(0xE000E100u + 4u * (uint32_t)(n))
#define NVIC_ICER(n)   REG32(0xE000E180u + 4u * (uint32_t)(n))
#define NVIC_ISPR(n)   REG32(0xE000E200u + 4u * (uint32_t)(n))
#define NVIC_IPR_BYTE(irq) (*(volatile uint8_t *)(uintptr_t)(0xE000E400u + (uint32_t)(irq)))
#define NVIC_PRIO_BITS 4u

#define SCB_VTOR   REG32(0xE000ED08u)
#define SCB_AIRCR  REG32(0xE000ED0Cu)
#define SCB_CCR    REG32(0xE000ED14u)
#define SCB_SHPR3  REG32(0xE000ED20u)
#define SCB_CFSR   REG32(0xE000ED28u)
#define SCB_HFSR   REG32(0xE000ED2Cu)
#define SCB_CPACR  REG32(0xE000ED88u)
#define SCB_AIRCR_VECTKEY     (0x05FAu << 16)
#define SCB_AIRCR_SYSRESETREQ (1u << 2)
#define SCB_CCR_DIV_0_TRP     (1u << 4)

#define DWT_CTRL     REG32(0xE0001000u)
#define DWT_CYCCNT   REG32(0xE0001004u)
#define DWT_CTRL_CYCCNTENA (1u << 0)
#define DEMCR        REG32(0xE000EDFCu)
#define DEMCR_TRCENA (1u << 24)

/* IRQ numbers of the STM32F405/407 vector table (RM0090 table 61). */
#define IRQ_CAN1_TX   19u
#define IRQ_CAN1_RX0  20u
#define IRQ_CAN1_RX1  21u
#define IRQ_CAN1_SCE  22u
#define IRQ_COUNT     82u

#if defined(PORT_REG_MOCK)
/* Native driver tests (tests/c/port_stm32f4/test_port_bxcan_driver.c): the
 * peripherals a driver uses become plain structs in RAM that the test
 * inspects, and the NVIC calls are recorded by the test. */
extern rcc_regs_t mock_rcc;
extern can_regs_t mock_can1;
extern flash_regs_t mock_flash;
#undef RCC
#define RCC (&mock_rcc)
#undef CAN1
#define CAN1 (&mock_can1)
#undef FLASH_IF
#define FLASH_IF (&mock_flash)
void nvic_enable_irq(uint32_t irq);
void nvic_disable_irq(uint32_t irq);
void nvic_set_pending(uint32_t irq);
void nvic_set_priority(uint32_t irq, uint32_t prio);
#else
static inline void nvic_enable_irq(uint32_t irq) { NVIC_ISER(irq >> 5) = 1u << (irq & 31u); }
static inline void nvic_disable_irq(uint32_t irq) { NVIC_ICER(irq >> 5) = 1u << (irq & 31u); }
static inline void nvic_set_pending(uint32_t irq) { NVIC_ISPR(irq >> 5) = 1u << (irq & 31u); }
/* prio 0 (highest) .. 15 (lowest); the 4 implemented bits are the top nibble. */
static inline void nvic_set_priority(uint32_t irq, uint32_t prio)
{
    NVIC_IPR_BYTE(irq) = (uint8_t)(prio << (8u - NVIC_PRIO_BITS));
}

static inline void cpu_irq_enable(void) { __asm__ volatile("cpsie i" ::: "memory"); }
static inline void cpu_irq_disable(void) { __asm__ volatile("cpsid i" ::: "memory"); }
static inline void cpu_wfi(void) { __asm__ volatile("wfi" ::: "memory"); }
static inline void cpu_dsb(void) { __asm__ volatile("dsb 0xF" ::: "memory"); }
static inline void cpu_isb(void) { __asm__ volatile("isb 0xF" ::: "memory"); }
#endif /* PORT_REG_MOCK */

#endif
