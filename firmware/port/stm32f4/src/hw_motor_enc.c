/* SPDX-License-Identifier: MIT */
/*
 * hw_motor_enc.c - H-bridge PWM on TIM1 CH1/CH2 plus direction pins, and the
 * two wheel encoders on TIM3 and TIM8 in quadrature encoder mode
 * (RM0090 17.3.16 "encoder interface mode").
 */
#include "port_hw.h"
#include "port_logic.h"
#include "stm32f4_regs.h"

static const board_pin_t pin_pwm_r = BOARD_PIN_PWM_RIGHT;
static const board_pin_t pin_pwm_l = BOARD_PIN_PWM_LEFT;
static const board_pin_t pin_r_in1 = BOARD_PIN_RIGHT_IN1;
static const board_pin_t pin_r_in2 = BOARD_PIN_RIGHT_IN2;
static const board_pin_t pin_l_in1 = BOARD_PIN_LEFT_IN1;
static const board_pin_t pin_l_in2 = BOARD_PIN_LEFT_IN2;
static const board_pin_t pin_stby = BOARD_PIN_STBY;

static uint32_t pwm_period; /* timer counts per PWM period (ARR + 1) */

void motor_init(const clock_tree_t *clk)
{
    /* Direction pins low (coast) and bridge in standby until the PWM runs. */
    gpio_output(&pin_r_in1, false);
    gpio_output(&pin_r_in2, false);
    gpio_output(&pin_l_in1, false);
    gpio_output(&pin_l_in2, false);
    gpio_output(&pin_stby, false);

    RCC->APB2ENR |= RCC_APB2ENR_TIM1EN;
    (void)RCC->APB2ENR;
    pwm_period = clk->tim_apb2_hz / BOARD_PWM_HZ; /* 8400 at 168 MHz */
    TIM1->CR1 = 0u;
    TIM1->PSC = 0u;
    TIM1->ARR = pwm_period - 1u;
    TIM1->CCR[0] = 0u;
    TIM1->CCR[1] = 0u;
    /* PWM mode 1 with preload: a new duty starts at the next period. */
    TIM1->CCMR1 = TIM_CCMR1_OC1M_PWM1 | TIM_CCMR1_OC1PE | TIM_CCMR1_OC2M_PWM1 | TIM_CCMR1_OC2PE;
    TIM1->CCER = TIM_CCER_CC1E | TIM_CCER_CC2E;
    TIM1->BDTR = TIM_BDTR_MOE; /* advanced timer: main output enable */
    TIM1->EGR = TIM_EGR_UG;
    TIM1->CR1 = TIM_CR1_ARPE | TIM_CR1_CEN;
    gpio_alt(&pin_pwm_r, GPIO_PULL_NONE);
    gpio_alt(&pin_pwm_l, GPIO_PULL_NONE);
    gpio_write(&pin_stby, true);
}

static void set_bridge(const hbridge_cmd_t *cmd, const board_pin_t *in1,
                       const board_pin_t *in2, volatile uint32_t *ccr)
{
    /* TB6612FNG truth table: IN1 H IN2 L = CW, L H = CCW, L L = stop (coast).
     * Change the duty first when slowing, the direction pins at once: the
     * preload applies the duty at the next 50 us period either way. */
    gpio_write(in1, cmd->dir == HBRIDGE_FORWARD);
    gpio_write(in2, cmd->dir == HBRIDGE_REVERSE);
    *ccr = cmd->compare;
}

void motor_set(fx_t volts_right, fx_t volts_left, fx_t supply_v)
{
    static hbridge_scale_t scale; /* supply_v 0 until the first call */
    hbridge_cmd_t r, l;
    if (scale.supply_v != supply_v || scale.period != pwm_period) {
        hbridge_scale_set(&scale, supply_v, pwm_period);
    }
    hbridge_from_voltage(volts_right, &scale, BOARD_RIGHT_MOTOR_INVERT != 0, &r);
    hbridge_from_voltage(volts_left, &scale, BOARD_LEFT_MOTOR_INVERT != 0, &l);
    set_bridge(&r, &pin_r_in1, &pin_r_in2, &TIM1->CCR[0]);
    set_bridge(&l, &pin_l_in1, &pin_l_in2, &TIM1->CCR[1]);
}

void motor_emergency_off(void)
{
    TIM1->CCR[0] = 0u;
    TIM1->CCR[1] = 0u;
    gpio_write(&pin_stby, false);
}

/* ---------------------------------------------------------------- encoders */
static encoder_ext_t enc_r, enc_l;

static void encoder_timer_init(tim_regs_t *t)
{
    t->CR1 = 0u;
    t->SMCR = TIM_SMCR_SMS_ENC3; /* x4: count both edges of both channels */
    /* TI1/TI2 inputs with digital filter 3 (f_CK_INT, N = 8): rejects glitches
     * shorter than 8 timer clocks (95 ns at 84 MHz). */
    t->CCMR1 = TIM_CCMR1_CC1S_TI1 | TIM_CCMR1_CC2S_TI2 | (3u << TIM_CCMR1_IC1F_POS) |
               (3u << TIM_CCMR1_IC2F_POS);
    t->CCER = 0u; /* non-inverted, rising edge polarity */
    t->PSC = 0u;
    t->ARR = 0xFFFFu;
    t->CNT = 0u;
    t->EGR = TIM_EGR_UG;
    t->CR1 = TIM_CR1_CEN;
}

void encoder_init(void)
{
    static const board_pin_t ra = BOARD_PIN_ENC_R_A, rb = BOARD_PIN_ENC_R_B;
    static const board_pin_t la = BOARD_PIN_ENC_L_A, lb = BOARD_PIN_ENC_L_B;
    RCC->APB1ENR |= RCC_APB1ENR_TIM3EN;
    RCC->APB2ENR |= RCC_APB2ENR_TIM8EN;
    (void)RCC->APB2ENR;
    gpio_alt(&ra, GPIO_PULL_UP); /* pull-ups for open-collector encoders */
    gpio_alt(&rb, GPIO_PULL_UP);
    gpio_alt(&la, GPIO_PULL_UP);
    gpio_alt(&lb, GPIO_PULL_UP);
    encoder_timer_init(TIM3);
    encoder_timer_init(TIM8);
    encoder_ext_init(&enc_r, (uint16_t)TIM3->CNT, BOARD_RIGHT_ENCODER_INVERT != 0);
    encoder_ext_init(&enc_l, (uint16_t)TIM8->CNT, BOARD_LEFT_ENCODER_INVERT != 0);
}

void encoder_read(uint32_t *right, uint32_t *left)
{
    *right = encoder_ext_update(&enc_r, (uint16_t)TIM3->CNT);
    *left = encoder_ext_update(&enc_l, (uint16_t)TIM8->CNT);
}
