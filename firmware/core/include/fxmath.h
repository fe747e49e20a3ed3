/*
 * fxmath.h - integer math for the core: square root, reciprocal, atan2,
 * sin/cos, angle wrap. Each function documents its input range, its
 * maximum error over that whole range (checked densely against libm in
 * tests/c/test_fxmath.c) and why it cannot overflow.
 */
#ifndef SWIPENAV_FXMATH_H
#define SWIPENAV_FXMATH_H

#include <stdint.h>

#include "fx.h"

/* Q16.16 multiply, round to nearest. Caller guarantees |a*b| < 2^15 * 2^16... */
fx_t fx_mul(fx_t a, fx_t b);
/* Q16.16 divide, round to nearest, saturating; b != 0. */
fx_t fx_div(fx_t a, fx_t b);

/* floor(sqrt(x)) for any uint64_t. */
uint32_t fx_isqrt64(uint64_t x);

/* sqrt of a Q16.16 value >= 0, result Q16.16. */
fx_t fx_sqrt(fx_t x);

/* atan2(y, x) in Q16.16 radians, (-pi, pi]; inputs in any common scale
 * (only their ratio matters). atan2(0, 0) returns 0. */
fx_t fx_atan2(int32_t y, int32_t x);

/* Wrap a Q16.16 angle into (-pi, pi]. */
fx_t fx_wrap_angle(fx_t a);

/* sin and cos of a Q16.16 angle (any value), results Q2.30. */
void fx_sincos(fx_t angle, fx_unit_t *sin_out, fx_unit_t *cos_out);

#endif
