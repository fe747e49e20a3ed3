/* SPDX-License-Identifier: MIT */
/*
 * port_hw.h - the chip drivers of the STM32F4 port (the only files that touch
 * registers besides startup.c). Each init returns 0 on success or a negative
 * code that names the step that timed out, so main can log it and light the
 * fault LED instead of hanging.
 */
#ifndef SWIPENAV_PORT_HW_H
#define SWIPENAV_PORT_HW_H

#include <stdbool.h>
#include <stdint.h>

#include "board.h"
#include "can_ring.h"
#include "fx.h"
#include "hal.h"

/* ---- clock tree ---- */
typedef enum {
    CLOCK_OK = 0,
    CLOCK_HSE_TIMEOUT = -1,    /* fell back to the HSI feeding the PLL */
    CLOCK_PLL_TIMEOUT = -2,    /* stayed on the 16 MHz HSI */
    CLOCK_SWITCH_TIMEOUT = -3, /* stayed on the 16 MHz HSI */
    CLOCK_NOT_CONFIGURED = -4  /* QEMU variant: RCC untouched, HSI assumed */
} clock_status_t;

typedef struct {
    uint32_t sysclk_hz, hclk_hz, pclk1_hz, pclk2_hz;
    uint32_t tim_apb1_hz, tim_apb2_hz; /* timer kernels: 2x PCLK when APB prescaler > 1 */
    clock_status_t status;
} clock_tree_t;

clock_status_t clock_init(clock_tree_t *out);
/* The clock tree at reset (HSI 16 MHz on every bus), for the QEMU variant. */
void clock_reset_values(clock_tree_t *out);

/* Busy-wait until (*reg & mask) == value or max_iterations polls. */
bool hw_wait(volatile uint32_t *reg, uint32_t mask, uint32_t value, uint32_t max_iterations);

/* ---- GPIO ---- */
void gpio_clock_enable_all(void);
void gpio_output(const board_pin_t *pin, bool initial_high);
void gpio_alt(const board_pin_t *pin, uint32_t pull);
void gpio_write(const board_pin_t *pin, bool high);

/* ---- debug log on USART2 ----
 * Lines go into a RAM ring; log_pump() moves bytes to the USART while its
 * data register is empty and never waits, so logging never costs a tick.
 * A full ring drops the line's tail (counted, printed as "~lost N"). */
void log_init(uint32_t pclk_hz, uint32_t baud);
void log_printf(const char *format, ...) __attribute__((format(printf, 1, 2)));
bool log_pump(void);       /* true while bytes are pending */
void log_flush(void);      /* blocking, for boot and fault paths */

/* ---- H-bridge ---- */
void motor_init(const clock_tree_t *clk);
void motor_set(fx_t volts_right, fx_t volts_left, fx_t supply_v);
void motor_emergency_off(void); /* from fault handlers: STBY low, PWM 0 */

/* ---- encoders ---- */
void encoder_init(void);
void encoder_read(uint32_t *right, uint32_t *left);

/* ---- bxCAN1 ---- */
typedef enum {
    CAN_OK = 0,
    CAN_BAD_BITRATE = -1,
    CAN_INIT_ENTER_TIMEOUT = -2,  /* INAK never set */
    CAN_INIT_LEAVE_TIMEOUT = -3   /* no 11 recessive bits seen: bus not idle or not wired */
} can_status_t;

can_status_t can_init(uint32_t pclk1_hz, uint32_t bitrate, uint8_t node_id,
                      can_ring_t *rx, can_ring_t *tx);
/* Queue a frame (main loop); the TX interrupt moves it to a free mailbox. */
bool can_send_frame(const can_frame_t *frame);
void can_get_health(can_health_t *out);
uint32_t can_timing_btr(void);

/* ---- independent watchdog ---- */
int iwdg_start(uint32_t timeout_ms);
void iwdg_refresh(void);
bool reset_was_watchdog(void); /* reads and clears the RCC reset flags */

/* ---- time base ---- */
void systick_start_1khz(uint32_t hclk_hz);
uint32_t systick_ticks(void);    /* ms since systick_start_1khz */
void cycle_counter_start(void);
uint32_t cycle_counter_now(void); /* DWT CYCCNT (core cycles) */

#endif
