/* SPDX-License-Identifier: MIT */
/*
 * m4_cost.c - bare-metal Cortex-M4 workload (QEMU mps2-an386) for counting
 * the Thumb-2 instructions of one planner step: planner_direction with a
 * full 32-entry table, then follower_step. tools/fxmath/m4_cost.sh runs it
 * under QEMU with one-instruction translation blocks and counts the
 * instructions executed between cost_begin() and cost_end().
 */
#include <stdint.h>

#include "follower.h"
#include "planner.h"

void cost_begin(void);
void cost_end(void);
void reset_handler(void);
int main(void);

__attribute__((noinline)) void cost_begin(void) { __asm volatile("" ::: "memory"); }
__attribute__((noinline)) void cost_end(void) { __asm volatile("" ::: "memory"); }

static obstacle_table_t table;
static uint32_t lcg = 12345u;
static volatile int32_t sink;

static fx_t rnd_fx(int32_t lo_mm, int32_t hi_mm)
{
    lcg = lcg * 1664525u + 1013904223u;
    int32_t mm = lo_mm + (int32_t)((lcg >> 8) % (uint32_t)(hi_mm - lo_mm));
    return (fx_t)(((int64_t)mm * 65536) / 1000);
}

#ifndef MIX
#define MIX 0 /* 0 mixed, 1 circles, 2 boxes */
#endif
#ifndef CALLS
#define CALLS 4
#endif

int main(void)
{
    follower_params_t fp = {26214, 13107, 1311, 19661, 3277};
    follower_output_t out;
    fx_vec2_t goal = {9 * 65536, 0};
    obstacle_table_clear(&table);
    for (uint8_t i = 0; i < PLANNER_MAX_OBSTACLES; i++) {
        int box = MIX == 2 || (MIX == 0 && (i & 1u));
        obstacle_t o = {true, (uint8_t)(box ? OBSTACLE_BOX : OBSTACLE_CIRCLE),
                        rnd_fx(1000, 11000), rnd_fx(-3000, 3000), rnd_fx(100, 500), 0};
        o.half_y_m = box ? rnd_fx(100, 500) : 0;
        obstacle_table_set(&table, i, &o);
    }
    for (int k = 0; k < CALLS; k++) {
        fx_vec2_t pos = {(fx_t)(k * 65536 * 2), (fx_t)((k % 7) * 10000 - 30000)};
        fx_unit_vec2_t dir = {0, 0};
        cost_begin();
        bool ok = planner_direction(&table, goal, 40 * 65536, 65536, pos, &dir);
        follower_step(&fp, FOLLOW_PRACTICAL, ok, dir, (fx_t)(k * 37), 9 * 65536 - pos.x, &out);
        cost_end();
        sink = out.v_left_mps;
    }
    return 0;
}

/* semihosting SYS_EXIT (ADP_Stopped_ApplicationExit) */
static void semihost_exit(void)
{
    register uint32_t r0 __asm("r0") = 0x18u;
    register uint32_t r1 __asm("r1") = 0x20026u;
    __asm volatile("bkpt 0xAB" : : "r"(r0), "r"(r1) : "memory");
}

void reset_handler(void)
{
    /* enable the FPU (CPACR CP10/CP11 full access): with -mfloat-abi=hard
     * GCC may move 64-bit integers through VFP registers */
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
    __asm volatile("dsb\n isb" ::: "memory");
    (void)main();
    semihost_exit();
    for (;;) {
    }
}

extern uint32_t __stack_top;
__attribute__((section(".vectors"), used)) static const void *const vectors[] = {
    &__stack_top, (const void *)reset_handler,
};
