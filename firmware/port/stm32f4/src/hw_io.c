/* SPDX-License-Identifier: MIT */
/*
 * hw_io.c - GPIO helpers and the USART2 debug log (RM0090 8, 30).
 */
#include <stdarg.h>

#include "fmt.h"
#include "port_hw.h"
#include "port_logic.h"
#include "stm32f4_regs.h"

void gpio_clock_enable_all(void)
{
    RCC->AHB1ENR |= RCC_AHB1ENR_GPIOAEN | RCC_AHB1ENR_GPIOBEN | RCC_AHB1ENR_GPIOCEN |
                    RCC_AHB1ENR_GPIODEN | RCC_AHB1ENR_GPIOEEN;
    (void)RCC->AHB1ENR; /* the enable must land before the first GPIO access */
}

static void gpio_mode(const board_pin_t *pin, uint32_t mode)
{
    gpio_regs_t *g = GPIO_PORT(pin->port);
    const uint32_t shift = 2u * pin->pin;
    g->MODER = (g->MODER & ~(3u << shift)) | (mode << shift);
    g->OSPEEDR = (g->OSPEEDR & ~(3u << shift)) | (GPIO_SPEED_HIGH << shift);
}

void gpio_write(const board_pin_t *pin, bool high)
{
    GPIO_PORT(pin->port)->BSRR = high ? (1u << pin->pin) : (1u << (pin->pin + 16u));
}

void gpio_output(const board_pin_t *pin, bool initial_high)
{
    gpio_write(pin, initial_high); /* level first: no glitch when the driver turns on */
    gpio_mode(pin, GPIO_MODE_OUTPUT);
}

void gpio_alt(const board_pin_t *pin, uint32_t pull)
{
    gpio_regs_t *g = GPIO_PORT(pin->port);
    const uint32_t afr = pin->pin >> 3;
    const uint32_t ashift = 4u * (pin->pin & 7u);
    g->AFR[afr] = (g->AFR[afr] & ~(0xFu << ashift)) | ((uint32_t)pin->af << ashift);
    const uint32_t shift = 2u * pin->pin;
    g->PUPDR = (g->PUPDR & ~(3u << shift)) | (pull << shift);
    gpio_mode(pin, GPIO_MODE_AF);
}

/* ---------------------------------------------------------------- log */
#define LOG_RING_SIZE 1024u /* power of two */
static char log_ring[LOG_RING_SIZE];
static uint32_t log_head; /* written by log_printf (main loop only) */
static uint32_t log_tail; /* written by log_pump (main loop only) */
static uint32_t log_lost;

void log_init(uint32_t pclk_hz, uint32_t baud)
{
    static const board_pin_t tx = BOARD_PIN_LOG_TX;
    static const board_pin_t rx = BOARD_PIN_LOG_RX;
    RCC->APB1ENR |= RCC_APB1ENR_USART2EN;
    (void)RCC->APB1ENR;
    gpio_alt(&tx, GPIO_PULL_NONE);
    gpio_alt(&rx, GPIO_PULL_UP);
    USART2->CR1 = 0u;
    USART2->BRR = usart_brr(pclk_hz, baud);
    USART2->CR2 = 0u; /* 1 stop bit */
    USART2->CR3 = 0u;
    USART2->CR1 = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE; /* 8N1 */
    log_head = log_tail = log_lost = 0u;
}

static void log_put(char c)
{
    if (log_head - log_tail >= LOG_RING_SIZE) {
        log_lost++;
        return;
    }
    log_ring[log_head & (LOG_RING_SIZE - 1u)] = c;
    log_head++;
}

void log_printf(const char *format, ...)
{
    static char line[256]; /* static: main-loop only, keeps the stack small */
    va_list ap;
    va_start(ap, format);
    (void)fmt_vformat(line, sizeof line, format, ap);
    va_end(ap);
    if (log_lost != 0u) {
        char note[24];
        (void)fmt_format(note, sizeof note, "~lost %u\r\n", (unsigned)log_lost);
        log_lost = 0u;
        for (const char *p = note; *p != '\0'; p++) {
            log_put(*p);
        }
    }
    for (const char *p = line; *p != '\0'; p++) {
        if (*p == '\n') {
            log_put('\r');
        }
        log_put(*p);
    }
}

bool log_pump(void)
{
    while (log_tail != log_head && (USART2->SR & USART_SR_TXE) != 0u) {
        USART2->DR = (uint8_t)log_ring[log_tail & (LOG_RING_SIZE - 1u)];
        log_tail++;
    }
    return log_tail != log_head;
}

void log_flush(void)
{
    /* Bounded: 1 KiB at 115200 baud is 90 ms; the poll count covers that
     * even at 168 MHz, so a dead USART cannot hang a fault path. */
    for (uint32_t i = 0u; i < 20000000u && log_pump(); i++) {
    }
    (void)hw_wait(&USART2->SR, USART_SR_TC, USART_SR_TC, 1000000u);
}
