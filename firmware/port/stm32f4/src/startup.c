/* SPDX-License-Identifier: MIT */
/*
 * startup.c - vector table and reset handler of the STM32F405/407
 * (RM0090 table 61: 16 core exceptions + 82 interrupts).
 *
 * The table is a struct whose first member is the initial stack pointer
 * (a data address) and the rest handler addresses, so it needs no
 * object-to-function pointer cast. Unused interrupts go to
 * Default_Handler, which treats an unexpected interrupt as a fault.
 */
#include <stdint.h>

#include "port.h"
#include "port_hw.h"
#include "stm32f4_regs.h"

extern uint32_t _estack, _sstack, _sidata, _sdata, _edata, _sbss, _ebss;
int main(void);

void Reset_Handler(void);
void Default_Handler(void);
void HardFault_Handler(void);

#define WEAK_ALIAS __attribute__((weak, alias("Default_Handler")))
void NMI_Handler(void) WEAK_ALIAS;
void MemManage_Handler(void) WEAK_ALIAS;
void BusFault_Handler(void) WEAK_ALIAS;
void UsageFault_Handler(void) WEAK_ALIAS;
void SVC_Handler(void) WEAK_ALIAS;
void DebugMon_Handler(void) WEAK_ALIAS;
void PendSV_Handler(void) WEAK_ALIAS;
void SysTick_Handler(void) WEAK_ALIAS;
void CAN1_TX_IRQHandler(void) WEAK_ALIAS;
void CAN1_RX0_IRQHandler(void) WEAK_ALIAS;
void CAN1_SCE_IRQHandler(void) WEAK_ALIAS;

typedef void (*handler_t)(void);

typedef struct {
    uint32_t *initial_sp;
    handler_t core[15];        /* Reset .. SysTick */
    handler_t irq[IRQ_COUNT];  /* IRQ 0 .. 81 */
} vector_table_t;


__attribute__((section(".isr_vector"), used))
const vector_table_t vector_table = {
    &_estack,
    {
        Reset_Handler,      /* 1 */
        NMI_Handler,        /* 2 */
        HardFault_Handler,  /* 3 */
        MemManage_Handler,  /* 4 */
        BusFault_Handler,   /* 5 */
        UsageFault_Handler, /* 6 */
        0, 0, 0, 0,         /* 7..10 reserved */
        SVC_Handler,        /* 11 */
        DebugMon_Handler,   /* 12 */
        0,                  /* 13 reserved */
        PendSV_Handler,     /* 14 */
        SysTick_Handler,    /* 15 */
    },
    {
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, /* 0..3 */
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, /* 4..7 */
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, /* 8..11 */
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, /* 12..15 */
        Default_Handler, Default_Handler, Default_Handler,                  /* 16..18 */
        CAN1_TX_IRQHandler,  /* 19 */
        CAN1_RX0_IRQHandler, /* 20 */
        Default_Handler,     /* 21 CAN1_RX1: FIFO1 unused */
        CAN1_SCE_IRQHandler, /* 22 */
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, /* 23..32 */
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, /* 33..42 */
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, /* 43..52 */
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, /* 53..62 */
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, /* 63..72 */
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler,                  /* 73..81 */
    },
};

/* Fill value of the unused stack, so the high-water mark can be measured. */
#define STACK_PAINT 0xC5C5C5C5u

__attribute__((noreturn)) void Reset_Handler(void)
{
    /* FPU on before any C code: with -mfloat-abi=hard the compiler may keep
     * integers in s-registers (CPACR CP10/CP11 full access, ARM DUI 0553 4.6.1). */
    SCB_CPACR |= (0xFu << 20);
    cpu_dsb();
    cpu_isb();
    /* The linker symbols are addresses, not objects: compare them as
     * integers. */
    const uint32_t *src = &_sidata;
    for (uint32_t *dst = &_sdata; (uintptr_t)dst < (uintptr_t)&_edata;) {
        *dst++ = *src++;
    }
    for (uint32_t *dst = &_sbss; (uintptr_t)dst < (uintptr_t)&_ebss;) {
        *dst++ = 0u;
    }
    /* Paint the stack below the current frame (startup uses a few words). */
    uintptr_t sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    for (uint32_t *p = &_sstack; (uintptr_t)p < sp - 64u; p++) {
        *p = STACK_PAINT;
    }
    SCB_CCR |= SCB_CCR_DIV_0_TRP; /* integer divide by zero traps instead of yielding 0 */
    (void)main();
    port_fatal("main returned", 0u, 0u);
    for (;;) {
    }
}

uint32_t stack_high_water_bytes(void)
{
    const uint32_t *p = &_sstack;
    while ((uintptr_t)p < (uintptr_t)&_estack && *p == STACK_PAINT) {
        p++;
    }
    return (uint32_t)((uintptr_t)&_estack - (uintptr_t)p);
}

void Default_Handler(void)
{
    /* IPSR holds the active exception number. */
    uint32_t ipsr;
    __asm__ volatile("mrs %0, ipsr" : "=r"(ipsr));
    port_fatal("unexpected exception", ipsr, 0u);
}

void HardFault_Handler(void)
{
    port_fatal("hard fault", SCB_CFSR, SCB_HFSR);
}
