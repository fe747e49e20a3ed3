/* SPDX-License-Identifier: MIT */
/*
 * test_rng.h - deterministic pseudo-random inputs for the C tests
 * (xorshift64*). Define TEST_RNG_SEED before including it to give a test its
 * own sequence; the state is per test program.
 */
#ifndef SWIPENAV_TEST_RNG_H
#define SWIPENAV_TEST_RNG_H

#include <stdint.h>

#ifndef TEST_RNG_SEED
#define TEST_RNG_SEED 0x9E3779B97F4A7C15u
#endif

static uint64_t rng_state = TEST_RNG_SEED;

static inline uint64_t rnd64(void)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return rng_state * 2685821657736338717u;
}

/* uniform in [lo, hi) */
static inline long double uniform(long double lo, long double hi)
{
    return lo + (hi - lo) * (long double)(rnd64() >> 11) / 9007199254740992.0L;
}

#endif
