/* SPDX-License-Identifier: MIT */
/*
 * fxmath.h - integer math for the core: square root, reciprocal, atan2,
 * sin/cos, angle wrap. Each function documents its input range, its
 * maximum error over that whole range (checked densely against libm in
 * tests/c/test_fxmath.c) and why it cannot overflow. The proofs are in the
 * comments of fxmath.c.
 *
 * Error summary (LSB = 2^-16 for Q16.16, 2^-30 for Q2.30):
 *   fx_mul       |err| <= 0.5 LSB (exactly rounded), saturates
 *   fx_div       |err| <= 0.5 LSB (exactly rounded), saturates
 *   fx_isqrt64   exact floor for every uint64_t
 *   fx_sqrt      |err| <= 0.5 LSB (exactly rounded) for every x >= 0
 *   fx_atan2     |err| <= 0.5 LSB + 2e-8 rad (7.65e-6 rad) for every input
 *   fx_wrap_angle|err| <= 0.5 LSB + 1e-9 rad vs the exact a mod 2 pi
 *   fx_sincos    |err| <= 3e-9 (3.2 LSB of Q2.30) for every angle
 *
 * Besides the API, this header holds the two division-free kernels the
 * planner and the follower use in their hot loops (static inline so that
 * they inline into planner.c; their lookup tables live in fxmath.c):
 *   fx_recip32_norm  1/d of a uint32 as mantissa + exponent
 *   fx_rsqrt64_norm  1/sqrt(s) of a uint64 as mantissa + exponent
 * Both are a CLZ normalisation, a 16-bit table lookup and two Newton steps;
 * only 32x32->64 multiplies, shifts and adds (no divide, Cortex-M0+ safe).
 */
#ifndef SWIPENAV_FXMATH_H
#define SWIPENAV_FXMATH_H

#include <stdint.h>

#include "fx.h"

/* Q16.16 multiply a*b, round to nearest (ties toward +inf). Any inputs; a
 * product outside the Q16.16 range saturates to INT32_MAX / INT32_MIN. */
fx_t fx_mul(fx_t a, fx_t b);
/* Q16.16 divide a/b, round to nearest (ties away from zero), saturating.
 * b == 0 is a caller error; it returns INT32_MAX for a >= 0, INT32_MIN for
 * a < 0. Uses a 64-bit integer division (not for hot loops: see
 * fx_recip32_norm). */
fx_t fx_div(fx_t a, fx_t b);

/* floor(sqrt(x)) for any uint64_t (exact). */
uint32_t fx_isqrt64(uint64_t x);

/* sqrt of a Q16.16 value, result Q16.16, exactly rounded. x < 0 returns 0. */
fx_t fx_sqrt(fx_t x);

/* atan2(y, x) in Q16.16 radians, in [-FX_PI, FX_PI] (the integers inside the
 * real interval (-pi, pi]); inputs in any common scale (only their ratio
 * matters), any int32 values. atan2(0, 0) returns 0; atan2(0, x < 0) returns
 * +FX_PI. */
fx_t fx_atan2(int32_t y, int32_t x);

/* Wrap a Q16.16 angle (any value) into [-FX_PI, FX_PI], i.e. (-pi, pi]. The
 * period is 2 pi to 40 bits, not the rounded FX_TWO_PI, so large angles do
 * not accumulate the 0.19 LSB/turn error of FX_TWO_PI. */
fx_t fx_wrap_angle(fx_t a);

/* sin and cos of a Q16.16 angle (any value), results Q2.30. */
void fx_sincos(fx_t angle, fx_unit_t *sin_out, fx_unit_t *cos_out);

/* ------------------------------------------------------------------ kernels */

/* Initial-guess tables (fxmath.c), Q1.15 unsigned, see fxmath.c. */
extern const uint16_t fx_rsqrt_table[192];
extern const uint16_t fx_recip_table[128];

/* The kernels must inline into their callers' loops even at -Os (a call per
 * kernel costs more than the kernel's own arithmetic on the M4). */
#define FX_INLINE static inline __attribute__((always_inline))

/* Count of leading zeros; v != 0. GCC/Clang builtin: one CLZ instruction on
 * Cortex-M3/M4, libgcc's integer __clzsi2 on Cortex-M0+. */
FX_INLINE int fx_clz32(uint32_t v)
{
    return __builtin_clz(v);
}

FX_INLINE int fx_clz64(uint64_t v)
{
    uint32_t hi = (uint32_t)(v >> 32);
    return hi != 0u ? fx_clz32(hi) : 32 + fx_clz32((uint32_t)v);
}

/*
 * Reciprocal of d (d >= 1). Returns z and sets *e so that
 *     1/d = z * 2^-(*e) * (1 + eps),   |eps| < 2^-29 (measured 9.4e-10),
 * z in [2^30 - 2, 2^31] (z ~ 2^30 / t for t = d 2^(n-32) in [1/2, 1), n =
 * clz(d)), *e = 62 - n in [31, 62].
 * Method: table of 1/t at the midpoints of 128 intervals (|rel err| <=
 * 2^-8.5), then two Newton steps z <- z (2 - t z) (each squares the relative
 * error: 2^-17, then 2^-34, below the 2^-30 truncation of the arithmetic;
 * exact Newton approaches from below, the truncations move it by a few
 * units either way).
 * Overflow: dn < 2^32, z <= 2^31 so dn*z < 2^63; t z <= 1 so the Q2.30
 * value tz <= 2^30 and 2^31 - tz in [2^30, 2^31); z * that < 2^62.
 */
FX_INLINE uint32_t fx_recip32_norm(uint32_t d, int *e)
{
    int n = fx_clz32(d);
    uint32_t dn = d << n;                                   /* t in Q0.32 */
    uint32_t z = (uint32_t)fx_recip_table[(dn >> 24) - 128u] << 15; /* Q2.30 */
    uint32_t tz = (uint32_t)(((uint64_t)dn * z) >> 32);     /* t z, Q2.30 */
    uint32_t two_tz = 0x80000000u - tz;                     /* 2 - t z, Q2.30 */
    z = (uint32_t)(((uint64_t)z * two_tz) >> 30);
    tz = (uint32_t)(((uint64_t)dn * z) >> 32);
    two_tz = 0x80000000u - tz;
    z = (uint32_t)(((uint64_t)z * two_tz) >> 30);
    *e = 62 - n;
    return z;
}

/*
 * Reciprocal square root of s (s >= 1). Returns y and sets *h so that
 *     1/sqrt(s) = y * 2^-(62 - *h) * (1 + eps),  |eps| < 2^-28.5 (measured
 * 1.8e-9), where *h = floor(clz64(s) / 2) in [0, 31], sn = s << 2h in
 * [2^62, 2^64), t = sn / 2^64 in [1/4, 1), y ~ 2^30 / sqrt(t) in
 * [2^30 - 4, 2^31 - 1] (the maximum, at t = 1/4, stays below 2^31: checked
 * exhaustively near t = 1/4 in the test, so y also fits an int32).
 * Also *t32_out = sn >> 32 (t in Q0.32), which callers use to form
 * sqrt(s) = (t32 * y >> 31) * 2^(1 - h) (Q1.31 mantissa of sqrt(t)).
 * Method: table of 1/sqrt(t) at the midpoints of 192 intervals (|rel err| <=
 * 2^-8.5), then two Newton steps y <- y (3 - t y^2) / 2 (error 1.5 e^2 per
 * step: 2^-16.4, then below the ~2^-29 truncation floor).
 * Overflow: t32 < 2^32, y <= 2^31: t32*y < 2^63 -> ty < 2^31; ty*y < 2^62 ->
 * tyy ~ 2^30 (within 2^-7 of it, so 3*2^30 - tyy in (2^30, 2^31]); y *
 * (3*2^30 - tyy) < 2^62.
 * fx_rsqrt_t32(t32) is the same for an already normalised t32 in
 * [2^30, 2^32): returns y = 2^30 / sqrt(t32 / 2^32) * (1 + eps).
 */
FX_INLINE uint32_t fx_rsqrt_t32(uint32_t t32)
{
    uint32_t y = (uint32_t)fx_rsqrt_table[(t32 >> 24) - 64u] << 15; /* Q2.30 */
    uint32_t ty = (uint32_t)(((uint64_t)t32 * y) >> 32);    /* t y, Q2.30 */
    uint32_t tyy = (uint32_t)(((uint64_t)ty * y) >> 30);    /* t y^2, Q2.30 */
    uint32_t three_tyy = 0xC0000000u - tyy;                 /* 3 - t y^2, Q2.30 */
    y = (uint32_t)(((uint64_t)y * three_tyy) >> 31);
    ty = (uint32_t)(((uint64_t)t32 * y) >> 32);
    tyy = (uint32_t)(((uint64_t)ty * y) >> 30);
    three_tyy = 0xC0000000u - tyy;
    return (uint32_t)(((uint64_t)y * three_tyy) >> 31);
}

FX_INLINE uint32_t fx_rsqrt64_norm(uint64_t s, int *h, uint32_t *t32_out)
{
    /* t32 = top word of s << 2h, from 32-bit shifts only (c = 2h or 2h-32
     * is even and <= 30; (lo >> 1) >> (31 - c) is lo >> (32 - c) without
     * the undefined shift by 32 when c = 0) */
    uint32_t hi = (uint32_t)(s >> 32), lo = (uint32_t)s, t32;
    int c;
    if (hi != 0u) {
        c = fx_clz32(hi) & ~1;
        t32 = (hi << c) | ((lo >> 1) >> (31 - c));
        *h = c >> 1;
    } else {
        c = fx_clz32(lo) & ~1;
        t32 = lo << c;
        *h = 16 + (c >> 1);
    }
    *t32_out = t32;
    return fx_rsqrt_t32(t32);
}

#endif
