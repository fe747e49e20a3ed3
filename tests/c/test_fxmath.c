/* SPDX-License-Identifier: MIT */
/*
 * test_fxmath.c - the integer math of firmware/core/src/fxmath.c against
 * libm (long double), densely over each function's whole input range, and
 * the error bounds documented in fxmath.h / fxmath.c.
 *
 * Every test prints the worst error it saw, so the documented bounds can be
 * compared with what is measured.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <cmocka.h>

#include "fxmath.h"

#define PI_L 3.141592653589793238462643383279502884L
#define LSB16 (1.0L / 65536.0L)
#define LSB30 (1.0L / 1073741824.0L)

#define TEST_RNG_SEED 0x9E3779B97F4A7C15u
#include "test_rng.h"
static int32_t rnd_i32(void)
{
    return (int32_t)(uint32_t)(rnd64() >> 32);
}
/* random int32 with a random magnitude scale (exercises every bit length) */
static int32_t rnd_i32_scaled(void)
{
    int32_t v = rnd_i32();
    unsigned sh = (unsigned)(rnd64() >> 59); /* 0..31 */
    return v >> sh;
}

/* ---------------------------------------------------------------- tables */

static void test_initial_guess_tables_match_libm(void **state)
{
    (void)state;
    for (unsigned i = 0; i < 192u; i++) {
        long double mid = (64.0L + i + 0.5L) / 256.0L;
        long double want = roundl(32768.0L / sqrtl(mid));
        assert_int_equal(fx_rsqrt_table[i], (uint16_t)want);
    }
    for (unsigned i = 0; i < 128u; i++) {
        long double mid = (128.0L + i + 0.5L) / 256.0L;
        long double want = roundl(32768.0L / mid);
        assert_int_equal(fx_recip_table[i], (uint16_t)want);
    }
}

/* ---------------------------------------------------------------- kernels */

static long double recip_rel_err(uint32_t d)
{
    int e;
    uint32_t z = fx_recip32_norm(d, &e);
    assert_true(z >= (1u << 30) - 2u && z <= (1u << 31));
    long double got = ldexpl((long double)z, -e);
    return got * (long double)d - 1.0L;
}

static void test_recip_kernel_relative_error_below_2_pow_minus_29(void **state)
{
    (void)state;
    long double worst = 0;
    for (uint32_t d = 1; d <= 70000u; d++) {
        long double r = fabsl(recip_rel_err(d));
        if (r > worst) worst = r;
    }
    /* every normalised mantissa region, stride 1021 over [2^31, 2^32) */
    for (uint64_t d = 0x80000000u; d <= 0xFFFFFFFFu; d += 1021u) {
        long double r = fabsl(recip_rel_err((uint32_t)d));
        if (r > worst) worst = r;
    }
    assert_true(fabsl(recip_rel_err(0xFFFFFFFFu)) < ldexpl(1.0L, -29));
    printf("  recip kernel: max |rel err| = %.3Le (2^%.2Lf)\n", worst, log2l(worst));
    assert_true(worst < ldexpl(1.0L, -29));
}

static long double rsqrt_rel_err(uint64_t s)
{
    int h;
    uint32_t t32;
    uint32_t y = fx_rsqrt64_norm(s, &h, &t32);
    assert_true(h >= 0 && h <= 31);
    assert_true(t32 >= (1u << 30));
    assert_true(y >= (1u << 30) - 4u && y < (1u << 31));
    long double got = ldexpl((long double)y, -(62 - h));
    return got * sqrtl((long double)s) - 1.0L;
}

static void test_rsqrt_kernel_relative_error_below_2_pow_minus_28_5(void **state)
{
    (void)state;
    long double worst = 0;
    for (uint64_t s = 1; s <= 70000u; s++) {
        long double r = fabsl(rsqrt_rel_err(s));
        if (r > worst) worst = r;
    }
    /* both normalisation parities, stride over the mantissa range */
    for (uint64_t t = 0x40000000u; t <= 0xFFFFFFFFu; t += 2039u) {
        uint64_t s_hi = (t << 32) | (rnd64() >> 32);
        long double r1 = fabsl(rsqrt_rel_err(s_hi));
        long double r2 = fabsl(rsqrt_rel_err(s_hi >> 1));
        if (r1 > worst) worst = r1;
        if (r2 > worst) worst = r2;
    }
    for (int i = 0; i < 200000; i++) {
        uint64_t s = rnd64() >> (rnd64() >> 58);
        if (s == 0) continue;
        long double r = fabsl(rsqrt_rel_err(s));
        if (r > worst) worst = r;
    }
    assert_true(fabsl(rsqrt_rel_err(UINT64_MAX)) < ldexpl(1.0L, -28.5));
    /* the largest outputs: every t32 in the first 2^22 above 1/4 stays below
     * 2^31 (so the planner may treat y as an int32) */
    for (uint32_t t = 0x40000000u; t < 0x40000000u + (1u << 22); t++) {
        assert_true(fx_rsqrt_t32(t) < (1u << 31));
    }
    printf("  rsqrt kernel: max |rel err| = %.3Le (2^%.2Lf)\n", worst, log2l(worst));
    assert_true(worst < ldexpl(1.0L, -28.5));
}

/* ---------------------------------------------------------------- mul/div */

static void check_mul(int32_t a, int32_t b, long double *worst)
{
    long double exact = (long double)a * (long double)b / 65536.0L; /* exact */
    fx_t got = fx_mul(a, b);
    if (exact >= 2147483647.5L) {
        assert_int_equal(got, INT32_MAX);
    } else if (exact < -2147483648.5L) {
        assert_int_equal(got, INT32_MIN);
    } else {
        long double err = fabsl((long double)got - exact);
        if (err > *worst) *worst = err;
        assert_true(err <= 0.5L);
    }
}

static void test_mul_exactly_rounded_and_saturating(void **state)
{
    (void)state;
    long double worst = 0;
    for (int i = 0; i < 1000000; i++) {
        check_mul(rnd_i32_scaled(), rnd_i32_scaled(), &worst);
    }
    for (int32_t a = -300; a <= 300; a++) {
        for (int32_t b = -300; b <= 300; b++) {
            check_mul(a, b, &worst);
        }
    }
    check_mul(INT32_MAX, INT32_MAX, &worst);
    check_mul(INT32_MIN, INT32_MIN, &worst);
    check_mul(INT32_MIN, INT32_MAX, &worst);
    check_mul(INT32_MIN, FX_ONE, &worst);
    assert_int_equal(fx_mul(FX_ONE, FX_ONE), FX_ONE);
    assert_int_equal(fx_mul(-3 * FX_ONE, FX_ONE / 2), -3 * FX_ONE / 2);
    printf("  fx_mul: max |err| = %.3Lf LSB\n", worst);
}

static void check_div(int32_t a, int32_t b, long double *worst)
{
    long double exact = (long double)a * 65536.0L / (long double)b;
    fx_t got = fx_div(a, b);
    if (exact >= 2147483647.5L) {
        assert_int_equal(got, INT32_MAX);
    } else if (exact <= -2147483648.5L) {
        assert_int_equal(got, INT32_MIN);
    } else {
        long double err = fabsl((long double)got - exact);
        if (err > *worst) *worst = err;
        assert_true(err <= 0.5L + 1e-9L);
    }
}

static void test_div_exactly_rounded_and_saturating(void **state)
{
    (void)state;
    long double worst = 0;
    for (int i = 0; i < 1000000; i++) {
        int32_t b = rnd_i32_scaled();
        if (b == 0) continue;
        check_div(rnd_i32_scaled(), b, &worst);
    }
    for (int32_t a = -300; a <= 300; a++) {
        for (int32_t b = -300; b <= 300; b++) {
            if (b != 0) check_div(a, b, &worst);
        }
    }
    check_div(INT32_MIN, -1, &worst);
    check_div(INT32_MIN, INT32_MIN, &worst);
    check_div(INT32_MAX, 1, &worst);
    check_div(1, INT32_MIN, &worst);
    assert_int_equal(fx_div(FX_ONE, 0), INT32_MAX);
    assert_int_equal(fx_div(-FX_ONE, 0), INT32_MIN);
    assert_int_equal(fx_div(3 * FX_ONE, 2 * FX_ONE), 3 * FX_ONE / 2);
    printf("  fx_div: max |err| = %.3Lf LSB\n", worst);
}

/* ---------------------------------------------------------------- sqrt */

static void check_isqrt(uint64_t x)
{
    uint64_t r = fx_isqrt64(x);
    /* r^2 <= x < (r+1)^2, evaluated without overflow */
    assert_true(r <= 0xFFFFFFFFu);
    assert_true(r * r <= x);
    assert_true(r == 0xFFFFFFFFu || (r + 1) * (r + 1) > x);
}

static void test_isqrt64_exact_floor_for_every_magnitude(void **state)
{
    (void)state;
    for (uint64_t x = 0; x < (1u << 20); x++) {
        check_isqrt(x);
    }
    for (int i = 0; i < 1000000; i++) {
        check_isqrt(rnd64() >> (rnd64() >> 58));
    }
    /* perfect squares and their neighbours at every scale */
    for (int i = 0; i < 300000; i++) {
        uint64_t k = rnd64() >> (32 + (rnd64() >> 59));
        uint64_t sq = k * k;
        check_isqrt(sq);
        if (sq > 0) check_isqrt(sq - 1);
        if (k < 0xFFFFFFFFu) check_isqrt(sq + 2 * k);  /* (k+1)^2 - 1 */
    }
    check_isqrt(UINT64_MAX);
    check_isqrt(UINT64_MAX - 1);
    check_isqrt(0xFFFFFFFE00000001u);  /* (2^32 - 1)^2 */
    check_isqrt(0xFFFFFFFE00000000u);
    assert_int_equal(fx_isqrt64(UINT64_MAX), 0xFFFFFFFFu);
}

static void check_sqrt(int32_t x, long double *worst)
{
    long double exact = sqrtl((long double)x / 65536.0L) * 65536.0L;
    long double err = fabsl((long double)fx_sqrt(x) - exact);
    if (err > *worst) *worst = err;
    assert_true(err <= 0.5L);
}

static void test_sqrt_exactly_rounded_over_whole_range(void **state)
{
    (void)state;
    long double worst = 0;
    for (int32_t x = 0; x < (1 << 20); x++) {
        check_sqrt(x, &worst);
    }
    for (int64_t x = 1 << 20; x <= INT32_MAX; x += 1021) {
        check_sqrt((int32_t)x, &worst);
    }
    check_sqrt(INT32_MAX, &worst);
    assert_int_equal(fx_sqrt(-5), 0);
    assert_int_equal(fx_sqrt(4 * FX_ONE), 2 * FX_ONE);
    printf("  fx_sqrt: max |err| = %.4Lf LSB\n", worst);
}

/* ---------------------------------------------------------------- atan2 */

#define ATAN2_BOUND (0.5L * LSB16 + 2e-8L)

static void check_atan2(int32_t y, int32_t x, long double *worst)
{
    fx_t got = fx_atan2(y, x);
    assert_true(got >= -FX_PI && got <= FX_PI);
    if (x == 0 && y == 0) {
        assert_int_equal(got, 0);
        return;
    }
    long double exact = atan2l((long double)y, (long double)x);
    long double err = fabsl((long double)got * LSB16 - exact);
    if (err > *worst) *worst = err;
    if (err > ATAN2_BOUND) {
        printf("atan2(%d, %d) = %d, exact %.12Lf, err %.3Le\n", y, x, got, exact, err);
    }
    assert_true(err <= ATAN2_BOUND);
}

static void test_atan2_error_within_half_lsb_plus_2e8(void **state)
{
    (void)state;
    long double worst = 0;
    for (int32_t y = -300; y <= 300; y++) {       /* exhaustive small grid */
        for (int32_t x = -300; x <= 300; x++) {
            check_atan2(y, x, &worst);
        }
    }
    /* 2^20 rays, each at a random scale up to 2^31 */
    for (int i = 0; i < (1 << 20); i++) {
        long double a = ((long double)i + 0.5L) / (long double)(1 << 20) * 2.0L * PI_L - PI_L;
        long double mag = ldexpl(1.0L, (int)(rnd64() % 31u)) * (1.0L + (long double)(rnd64() >> 11) / 9007199254740992.0L) - 1.0L;
        if (mag > 2147483647.0L) mag = 2147483647.0L;
        int32_t x = (int32_t)lrintl(mag * cosl(a));
        int32_t y = (int32_t)lrintl(mag * sinl(a));
        check_atan2(y, x, &worst);
    }
    for (int i = 0; i < 300000; i++) {
        check_atan2(rnd_i32(), rnd_i32(), &worst);
    }
    const int32_t edge[] = {0, 1, -1, INT32_MAX, INT32_MIN, INT32_MIN + 1, 1 << 30, -(1 << 30)};
    for (size_t i = 0; i < sizeof edge / sizeof edge[0]; i++) {
        for (size_t j = 0; j < sizeof edge / sizeof edge[0]; j++) {
            check_atan2(edge[i], edge[j], &worst);
        }
    }
    printf("  fx_atan2: max |err| = %.4Le rad (%.3Lf LSB)\n", worst, worst / LSB16);
}

static void test_atan2_axes_and_negative_x_axis_is_plus_pi(void **state)
{
    (void)state;
    assert_int_equal(fx_atan2(0, 0), 0);
    assert_int_equal(fx_atan2(0, 5), 0);
    assert_int_equal(fx_atan2(0, -5), FX_PI);        /* (-pi, pi]: +pi */
    assert_int_equal(fx_atan2(0, INT32_MIN), FX_PI);
    assert_int_equal(fx_atan2(7, 0), FX_HALF_PI);
    assert_int_equal(fx_atan2(-7, 0), -FX_HALF_PI);
    assert_int_equal(fx_atan2(INT32_MIN, 0), -FX_HALF_PI);
    assert_int_equal(fx_atan2(-1, INT32_MIN), -FX_PI);  /* just below -pi + 0: stays in range */
}

/* ---------------------------------------------------------------- wrap */

static void check_wrap(int32_t a, long double *worst)
{
    fx_t got = fx_wrap_angle(a);
    assert_true(got >= -FX_PI && got <= FX_PI);
    long double v = (long double)a * LSB16;
    long double k = roundl(v / (2.0L * PI_L));
    long double exact = v - k * 2.0L * PI_L;
    if (exact <= -PI_L) exact += 2.0L * PI_L;
    if (exact > PI_L) exact -= 2.0L * PI_L;
    long double err = fabsl((long double)got * LSB16 - exact);
    if (err > *worst) *worst = err;
    assert_true(err <= 0.5L * LSB16 + 1e-9L);
}

static void test_wrap_angle_half_lsb_over_whole_int32_range(void **state)
{
    (void)state;
    long double worst = 0;
    for (int64_t a = INT32_MIN; a <= INT32_MAX; a += 2039) {
        check_wrap((int32_t)a, &worst);
    }
    /* every value near each odd multiple of pi, where the wrap switches */
    for (int k = -5215; k <= 5215; k += (k > -20 && k < 20) ? 1 : 97) {
        long double c = (2.0L * k + 1.0L) * PI_L * 65536.0L;
        for (int d = -40; d <= 40; d++) {
            long double v = c + d;
            if (v > INT32_MIN && v < INT32_MAX) check_wrap((int32_t)lrintl(v), &worst);
        }
    }
    check_wrap(INT32_MAX, &worst);
    check_wrap(INT32_MIN, &worst);
    assert_int_equal(fx_wrap_angle(FX_PI), FX_PI);
    assert_int_equal(fx_wrap_angle(-FX_PI), -FX_PI);
    assert_int_equal(fx_wrap_angle(FX_PI + 1), -FX_PI);
    check_wrap(3 * FX_HALF_PI, &worst);
    assert_true(fx_wrap_angle(3 * FX_HALF_PI) < 0);
    printf("  fx_wrap_angle: max |err| = %.4Le rad (%.4Lf LSB)\n", worst, worst / LSB16);
}

/* ---------------------------------------------------------------- sincos */

#define SINCOS_BOUND 3e-9L

static void check_sincos(int32_t a, long double *ws, long double *wc)
{
    fx_unit_t s, c;
    fx_sincos(a, &s, &c);
    assert_true(s >= -FX_UNIT_ONE && s <= FX_UNIT_ONE);
    assert_true(c >= -FX_UNIT_ONE && c <= FX_UNIT_ONE);
    long double v = (long double)a * LSB16;
    long double es = fabsl((long double)s * LSB30 - sinl(v));
    long double ec = fabsl((long double)c * LSB30 - cosl(v));
    if (es > *ws) *ws = es;
    if (ec > *wc) *wc = ec;
    if (es > SINCOS_BOUND || ec > SINCOS_BOUND) {
        printf("sincos(%d): %d %d, errs %.3Le %.3Le\n", a, s, c, es, ec);
    }
    assert_true(es <= SINCOS_BOUND && ec <= SINCOS_BOUND);
}

static void test_sincos_error_below_3e9_over_whole_int32_range(void **state)
{
    (void)state;
    long double ws = 0, wc = 0;
    for (int32_t a = -FX_TWO_PI; a <= FX_TWO_PI; a++) {   /* every angle in +-1 turn */
        check_sincos(a, &ws, &wc);
    }
    for (int64_t a = INT32_MIN; a <= INT32_MAX; a += 4093) {
        check_sincos((int32_t)a, &ws, &wc);
    }
    check_sincos(INT32_MAX, &ws, &wc);
    check_sincos(INT32_MIN, &ws, &wc);
    fx_unit_t s, c;
    fx_sincos(0, &s, &c);
    assert_int_equal(s, 0);
    assert_int_equal(c, FX_UNIT_ONE);
    printf("  fx_sincos: max |err| sin = %.3Le, cos = %.3Le (%.2Lf / %.2Lf LSB of Q2.30)\n",
           ws, wc, ws / LSB30, wc / LSB30);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_initial_guess_tables_match_libm),
        cmocka_unit_test(test_recip_kernel_relative_error_below_2_pow_minus_29),
        cmocka_unit_test(test_rsqrt_kernel_relative_error_below_2_pow_minus_28_5),
        cmocka_unit_test(test_mul_exactly_rounded_and_saturating),
        cmocka_unit_test(test_div_exactly_rounded_and_saturating),
        cmocka_unit_test(test_isqrt64_exact_floor_for_every_magnitude),
        cmocka_unit_test(test_sqrt_exactly_rounded_over_whole_range),
        cmocka_unit_test(test_atan2_error_within_half_lsb_plus_2e8),
        cmocka_unit_test(test_atan2_axes_and_negative_x_axis_is_plus_pi),
        cmocka_unit_test(test_wrap_angle_half_lsb_over_whole_int32_range),
        cmocka_unit_test(test_sincos_error_below_3e9_over_whole_int32_range),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
