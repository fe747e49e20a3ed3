/* SPDX-License-Identifier: MIT */
/*
 * board.h - pin-out and board constants of the one board this port targets:
 * ST's STM32F4DISCOVERY (MB997, STM32F407VGT6, 8 MHz HSE crystal), with
 *   - a 3.3 V CAN transceiver (SN65HVD230; or a TJA1050 fed from 5 V with its
 *     RXD through a divider/level shifter) on CAN1,
 *   - a TB6612FNG dual H-bridge (or an L298N: IN1/IN2 = direction, ENA/ENB =
 *     PWM), and
 *   - two quadrature wheel encoders (3.3 V push-pull or open-collector with
 *     pull-ups).
 *
 * Pins were chosen among the ones the Discovery board leaves free (its user
 * manual UM1472, table 7): PB9 (CAN1_TX's usual partner of PB8) is the audio
 * codec's I2C SDA, so CAN1 uses PD0/PD1; PA0 carries the user button and
 * PD12..PD15 the LEDs, so the encoders use TIM3 on PB4/PB5 and TIM8 on
 * PC6/PC7 (PC7 also reaches the CS43L22's MCLK input, harmless while the
 * codec is held in reset by PD4 low).
 *
 *   function                 pin   AF  peripheral      wire to
 *   CAN1_RX                  PD0   9   bxCAN1          transceiver RXD (R)
 *   CAN1_TX                  PD1   9   bxCAN1          transceiver TXD (D)
 *   USART2_TX (debug log)    PA2   7   USART2 115200   USB-serial RX
 *   USART2_RX                PA3   7   USART2          USB-serial TX
 *   PWM right (PWMA)         PE9   1   TIM1_CH1 20 kHz TB6612 PWMA / L298N ENA
 *   PWM left  (PWMB)         PE11  1   TIM1_CH2 20 kHz TB6612 PWMB / L298N ENB
 *   right IN1 / IN2          PE7 / PE8     GPIO out    AIN1 / AIN2
 *   left  IN1 / IN2          PE10 / PE12   GPIO out    BIN1 / BIN2
 *   bridge standby (STBY)    PE14          GPIO out    STBY (high = run)
 *   right encoder A / B      PB4 / PB5  2  TIM3 CH1/CH2 encoder x4
 *   left  encoder A / B      PC6 / PC7  3  TIM8 CH1/CH2 encoder x4
 *   fault LED (red LD5)      PD14          GPIO out
 *   alive LED (green LD4)    PD12          GPIO out, toggles at 1 Hz
 *   SWD (ST-LINK/V2 on board) PA13 / PA14
 */
#ifndef SWIPENAV_BOARD_H
#define SWIPENAV_BOARD_H

#include <stdint.h>

#define BOARD_NAME "STM32F4DISCOVERY (STM32F407VG)"

/* Clock tree: HSE 8 MHz -> PLL (M 8, N 336, P 2, Q 7) -> SYSCLK 168 MHz,
 * AHB 168 MHz, APB1 42 MHz (timers 84 MHz), APB2 84 MHz (timers 168 MHz),
 * 48 MHz for USB. RM0090 6.3.2: VCO input 1 MHz, VCO 336 MHz. */
#define BOARD_HSE_HZ 8000000u
#define BOARD_HSI_HZ 16000000u
#define BOARD_PLL_M 8u        /* with HSE; 16 with the HSI fallback */
#define BOARD_PLL_N 336u
#define BOARD_PLL_P_DIV 2u
#define BOARD_PLL_Q 7u
#define BOARD_FLASH_LATENCY 5u /* wait states at 168 MHz, 2.7-3.6 V (RM0090 table 10) */

/* Nominal LSI (RM0090 / datasheet: 17..47 kHz): the watchdog timeout below is
 * 100 ms at 32 kHz, 68..276 ms over the LSI spread. */
#define BOARD_LSI_HZ 32000u
#define BOARD_IWDG_TIMEOUT_MS 100u

#define BOARD_LOG_BAUD 115200u
#define BOARD_PWM_HZ 20000u   /* above hearing, below the TB6612's 100 kHz */

typedef struct {
    uint8_t port;   /* GPIO_PORT_A .. */
    uint8_t pin;    /* 0..15 */
    uint8_t af;     /* alternate function number, 0 for GPIO */
} board_pin_t;

#define BOARD_PIN_CAN_RX     {3u, 0u, 9u}   /* PD0 */
#define BOARD_PIN_CAN_TX     {3u, 1u, 9u}   /* PD1 */
#define BOARD_PIN_LOG_TX     {0u, 2u, 7u}   /* PA2 */
#define BOARD_PIN_LOG_RX     {0u, 3u, 7u}   /* PA3 */
#define BOARD_PIN_PWM_RIGHT  {4u, 9u, 1u}   /* PE9  TIM1_CH1 */
#define BOARD_PIN_PWM_LEFT   {4u, 11u, 1u}  /* PE11 TIM1_CH2 */
#define BOARD_PIN_RIGHT_IN1  {4u, 7u, 0u}   /* PE7 */
#define BOARD_PIN_RIGHT_IN2  {4u, 8u, 0u}   /* PE8 */
#define BOARD_PIN_LEFT_IN1   {4u, 10u, 0u}  /* PE10 */
#define BOARD_PIN_LEFT_IN2   {4u, 12u, 0u}  /* PE12 */
#define BOARD_PIN_STBY       {4u, 14u, 0u}  /* PE14 */
#define BOARD_PIN_ENC_R_A    {1u, 4u, 2u}   /* PB4 TIM3_CH1 */
#define BOARD_PIN_ENC_R_B    {1u, 5u, 2u}   /* PB5 TIM3_CH2 */
#define BOARD_PIN_ENC_L_A    {2u, 6u, 3u}   /* PC6 TIM8_CH1 */
#define BOARD_PIN_ENC_L_B    {2u, 7u, 3u}   /* PC7 TIM8_CH2 */
#define BOARD_PIN_LED_FAULT  {3u, 14u, 0u}  /* PD14 red LD5 */
#define BOARD_PIN_LED_ALIVE  {3u, 12u, 0u}  /* PD12 green LD4 */
#define BOARD_PIN_CODEC_RST  {3u, 4u, 0u}   /* PD4 CS43L22 reset, held low */

/* The left motor and encoder are mounted mirrored: forward for the robot is
 * the opposite rotation of the left shaft. */
#define BOARD_RIGHT_MOTOR_INVERT 0
#define BOARD_LEFT_MOTOR_INVERT 1
#define BOARD_RIGHT_ENCODER_INVERT 0
#define BOARD_LEFT_ENCODER_INVERT 1

/* CAN: node id and bit rate, overridable from make (NODE_ID=, CAN_BITRATE=). */
#ifndef PORT_NODE_ID
#define PORT_NODE_ID 0u
#endif
#ifndef PORT_CAN_BITRATE
#define PORT_CAN_BITRATE 500000u
#endif

#endif
