/* SPDX-License-Identifier: MIT */
/*
 * test_odometry_fast_paths.c - odometry.c's one-multiply fast paths are
 * bit-identical to exact 128-bit arithmetic at every geometry that
 * odometry_params_valid() accepts, up to its extremes (r from 1 LSB to 1 m,
 * L from 1 LSB to 16 m, 1 to 2^22 counts per revolution):
 *   mul_q64_round   position: round(acc * k_pos / 2^64)
 *   scale_q32       wheel speed and omega: sat(round(n * k / 2^32)), on both
 *                   sides of the switch to odometry_mul_shr at n = lim
 *   heading_from_num  no overflow at heading_num = turn_den - 1
 * The functions are static, so this test compiles odometry.c itself (it
 * then does not link the library's copy).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "../../firmware/core/src/odometry.c"

#define TEST_RNG_SEED 0x0D0ED0F1A57A7A75u
#include "test_rng.h"

__extension__ typedef __int128 i128;

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* round(p / 2^s), half away from zero (the core's rounding rule) */
static i128 ref_round_shr(i128 p, unsigned s)
{
    const i128 mag = p < 0 ? -p : p;
    const i128 q = (mag + ((i128)1 << (s - 1u))) >> s;
    return p < 0 ? -q : q;
}

static int64_t ref_sat_fx(i128 v)
{
    if (v > INT32_MAX) return INT32_MAX;
    if (v < INT32_MIN) return INT32_MIN;
    return (int64_t)v;
}

/* a magnitude of a random bit length 0..bits, then a random sign */
static int64_t rnd_signed(unsigned bits)
{
    const unsigned len = (unsigned)(rnd64() % (bits + 1u));
    const uint64_t m = len == 0u ? 0u : rnd64() >> (64u - len);
    return (rnd64() & 1u) ? -(int64_t)m : (int64_t)m;
}

/* Every geometry of the grid that odometry_params_valid() accepts, derived. */
static const fx_t radii[] = { 1, 7, 3277, 65535, 65536 };
static const fx_t bases[] = { 1, 100, 19661, 16 * 65536 };
static const uint32_t cprs[] = { 1u, 3u, 512u, 61440u, 1u << 22 };

typedef void (*geometry_check_t)(const odometry_t *odo, const odometry_params_t *p);

static unsigned for_each_valid_geometry(geometry_check_t check)
{
    unsigned n = 0;
    size_t i, j, k;
    for (i = 0; i < sizeof radii / sizeof radii[0]; ++i) {
        for (j = 0; j < sizeof bases / sizeof bases[0]; ++j) {
            for (k = 0; k < sizeof cprs / sizeof cprs[0]; ++k) {
                const odometry_params_t p = { radii[i], bases[j], cprs[k] };
                odometry_t odo;
                if (!odometry_params_valid(&p)) continue;
                memset(&odo, 0, sizeof odo);
                derive(&odo, &p);
                check(&odo, &p);
                ++n;
            }
        }
    }
    return n;
}

static void test_mul_q64_round_equals_128_bit_rounding_over_the_whole_range(void **state)
{
    (void)state;
    const int64_t a_edges[] = { 0, 1, -1, 2, -2, 6, -6, INT64_MAX, -INT64_MAX, INT64_MAX - 1 };
    const uint64_t b_edges[] = { 0u, 1u, (uint64_t)1 << 62, ((uint64_t)1 << 63) - 1u, (uint64_t)1 << 32,
                                 0xFFFFFFFFu };
    size_t i, j;
    long t;
    for (i = 0; i < sizeof a_edges / sizeof a_edges[0]; ++i) {
        for (j = 0; j < sizeof b_edges / sizeof b_edges[0]; ++j) {
            const int64_t a = a_edges[i];
            const uint64_t b = b_edges[j];
            assert_true(mul_q64_round(a, b) == (int64_t)ref_round_shr((i128)a * (i128)b, 64u));
        }
    }
    /* exact halves: a * 2^62 / 2^64 = a / 4 with a = 2 mod 4 rounds away from 0 */
    for (t = 0; t < 1000; ++t) {
        const int64_t a = (int64_t)(((rnd64() >> 3) & ~(uint64_t)3) | 2u) * ((t & 1) ? -1 : 1);
        const int64_t want = a > 0 ? a / 4 + 1 : a / 4 - 1;
        assert_true(mul_q64_round(a, (uint64_t)1 << 62) == want);
    }
    for (t = 0; t < 2000000; ++t) {
        int64_t a = rnd_signed(63);
        const uint64_t b = (uint64_t)rnd_signed(63) & (((uint64_t)1 << 63) - 1u);
        if (a == INT64_MIN) a = -INT64_MAX;
        const int64_t got = mul_q64_round(a, b);
        if (got != (int64_t)ref_round_shr((i128)a * (i128)b, 64u)) {
            fail_msg("mul_q64_round(%lld, %llu) = %lld", (long long)a, (unsigned long long)b, (long long)got);
        }
        assert_true(got == odometry_mul_shr(a, (int64_t)b, 64u));
    }
}

static void expect_scale(int64_t n, uint64_t k, uint64_t lim, const odometry_params_t *p, const char *what)
{
    const int64_t want = ref_sat_fx(ref_round_shr((i128)n * (i128)k, 32u));
    const fx_t got = scale_q32(n, k, lim);
    if ((int64_t)got != want) {
        fail_msg("%s: r %d L %d cpr %u: scale_q32(%lld) = %d, want %lld", what, (int)p->wheel_radius_m,
                 (int)p->wheel_base_m, (unsigned)p->counts_per_rev, (long long)n, (int)got, (long long)want);
    }
}

static void check_scale(uint64_t k, uint64_t lim, const odometry_params_t *p, const char *what)
{
    /* |n| up to 2^34: a count delta over the 8-tick window (8 x 2^31), or a
     * Q16.16 speed difference (2^32) */
    const int64_t edges[] = { 0, 1, (int64_t)lim - 1, (int64_t)lim, (int64_t)lim + 1, (int64_t)1 << 32,
                              (int64_t)1 << 34 };
    size_t i;
    long t;
    for (i = 0; i < 2u * (sizeof edges / sizeof edges[0]); ++i) {
        expect_scale((i & 1u) ? -edges[i / 2u] : edges[i / 2u], k, lim, p, what);
    }
    for (t = 0; t < 20000; ++t) {
        /* half of them within 2^10 of the fast path's limit */
        const int64_t n = (t & 1) ? rnd_signed(34) : ((int64_t)lim + rnd_signed(10)) * ((t & 2) ? -1 : 1);
        expect_scale(n, k, lim, p, what);
    }
}

static void check_speed_and_omega(const odometry_t *odo, const odometry_params_t *p)
{
    /* the fast path's own precondition: |n| <= lim keeps |n| k + 2^31 < 2^63 */
    assert_true((i128)odo->speed_lim * odo->k_speed + ((i128)1 << 31) < ((i128)1 << 63));
    assert_true((i128)odo->omega_lim * odo->k_omega + ((i128)1 << 31) < ((i128)1 << 63));
    check_scale((uint64_t)odo->k_speed, odo->speed_lim, p, "speed");
    check_scale(odo->k_omega, odo->omega_lim, p, "omega");
}

static void test_scale_q32_fast_path_is_exact_at_every_valid_geometry(void **state)
{
    (void)state;
    assert_true(for_each_valid_geometry(check_speed_and_omega) >= 40u);
}

static void check_position(const odometry_t *odo, const odometry_params_t *p)
{
    long t;
    (void)p;
    assert_true(odo->k_pos > 0 && odo->k_pos < ((int64_t)1 << 58));
    for (t = 0; t < 20000; ++t) {
        int64_t acc = rnd_signed(63);
        if (acc == INT64_MIN) acc = -INT64_MAX;
        assert_true(mul_q64_round(acc, (uint64_t)odo->k_pos) ==
                    (int64_t)ref_round_shr((i128)acc * (i128)odo->k_pos, 64u));
    }
}

static void test_position_scaling_is_exact_at_every_valid_geometry(void **state)
{
    (void)state;
    assert_true(for_each_valid_geometry(check_position) >= 40u);
}

static void check_heading(const odometry_t *odo, const odometry_params_t *p)
{
    const int64_t nums[] = { 0, 1, odo->turn_den / 4, odo->turn_den / 2, odo->turn_den - 1 };
    size_t i;
    (void)p;
    for (i = 0; i < sizeof nums / sizeof nums[0]; ++i) {
        odometry_t o = *odo;
        o.theta0_rad = 0;
        const double want = fmod(2.0 * M_PI * (double)nums[i] / (double)odo->turn_den, 2.0 * M_PI);
        const double want_wrapped = want > M_PI ? want - 2.0 * M_PI : want;
        const double got = (double)heading_from_num(&o, nums[i]) / 65536.0;
        double err = fabs(got - want_wrapped);
        if (err > M_PI) err = 2.0 * M_PI - err; /* pi and -pi are the same heading */
        if (err > 2.0 / 65536.0) {
            fail_msg("L %d cpr %u: heading_from_num(%lld) = %.7f rad, want %.7f", (int)odo->derived_for.wheel_base_m,
                     (unsigned)odo->derived_for.counts_per_rev, (long long)nums[i], got, want_wrapped);
        }
    }
}

static void test_heading_is_within_two_lsb_up_to_a_full_turn_at_every_valid_geometry(void **state)
{
    (void)state;
    assert_true(for_each_valid_geometry(check_heading) >= 40u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mul_q64_round_equals_128_bit_rounding_over_the_whole_range),
        cmocka_unit_test(test_scale_q32_fast_path_is_exact_at_every_valid_geometry),
        cmocka_unit_test(test_position_scaling_is_exact_at_every_valid_geometry),
        cmocka_unit_test(test_heading_is_within_two_lsb_up_to_a_full_turn_at_every_valid_geometry),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
