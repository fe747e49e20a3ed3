/* SPDX-License-Identifier: MIT */
/*
 * wheel_pi.c - per-wheel PI velocity loop, 1 kHz, voltage saturation and
 * anti-windup. The plant it closes is one wheel of paper eq. (3) (mass matrix
 * corrected per NOTES.md section 2); the gains are derived in robot_config.h.
 *
 *   e      = ref - meas                                   [rad/s]
 *   u_P    = K_p e                                        [V]
 *   u_I(k) = u_I(k-1) + K_i e dt,  dt = 1 ms               [V]
 *   u      = sat(u_P + u_I, +-u_max)
 *
 * Number formats (all intermediate arithmetic in int64_t, Q32.32 volts):
 *   ref, meas, K_p, K_i, u_max : Q16.16 (fx_t).
 *   e          : int64 Q16.16, |e| clamped to INT32_MAX (32768 rad/s).
 *   K_p e      : Q32.32 volts, |.| <= 2^31 * 2^31 = 2^62.
 *   integral   : Q32.32 volts (wheel_pi_t.integral), clamped to
 *                [-u_max, +u_max], so |integral| <= 2^31 * 2^16 = 2^47.
 *   K_i e dt   : (K_i e) is Q32.32 V/s, |.| <= 2^62; divided by 1000 (dt) and
 *                rounded: Q32.32 volts, |.| < 2^53.
 *   u_P + u_I  : |.| <= 2^62 + 2^47 < 2^63, no overflow for ANY int32 inputs,
 *                gains and u_max (tests/c/test_wheel_pi.c drives the extremes
 *                under UBSan).
 * The output is rounded to Q16.16 after saturation, so it is always inside
 * [-u_max, u_max].
 *
 * Anti-windup: conditional integration (clamping). The new integral is
 * computed; it is discarded (the integrator holds) when the unsaturated
 * output u_P + u_I(new) exceeds +-u_max AND the error drives it further into
 * that limit. The integral is also clamped to +-u_max: the integrator alone
 * can never ask for more than the bridge can give. Conditional integration
 * needs no extra tuning gain (back-calculation would need a tracking time
 * constant) and recovers from saturation as soon as the error changes sign.
 */
#include "wheel_pi.h"

#include <stdint.h>

#define WHEEL_PI_TICKS_PER_S 1000
#define WHEEL_PI_HALF_TICKS 500u /* WHEEL_PI_TICKS_PER_S / 2, for rounding */
#if WHEEL_PI_TICKS_PER_S != 1000
#error "udiv_1000() below divides by 1000: change it with the tick rate"
#endif

/* Round-half-away-from-zero division of a Q32.32 value to Q16.16 (>> 16),
 * written without right-shifting a negative value (implementation-defined in
 * C99). |x| < 2^63 - 2^15 by the bounds above. */
static fx_t q32_to_fx(int64_t x)
{
    if (x >= 0) {
        return (fx_t)((x + (1 << 15)) >> 16);
    }
    return (fx_t) - (int64_t)((-x + (1 << 15)) >> 16);
}

/* floor(x / 1000) for any uint64 x without a 64-bit division (on
 * Cortex-M4 a libgcc __aeabi_ldivmod call, about 80-120 instructions):
 * long division in three digits of 32, 22 and 10 bits with the 32-bit
 * hardware divide (UDIV). Each partial dividend fits 32 bits: (remainder
 * < 1000 < 2^10) * 2^22 + 22 bits < 2^32, and 2^10 * 2^10 + 10 bits
 * < 2^20; the quotient digits are < 2^23, < 2^22 and < 2^10. Exact. */
static uint64_t udiv_1000(uint64_t x)
{
    const uint32_t hi = (uint32_t)(x >> 32), lo = (uint32_t)x;
    const uint32_t q2 = hi / 1000u, r2 = hi % 1000u;
    const uint32_t t1 = (r2 << 22) | (lo >> 10);
    const uint32_t q1 = t1 / 1000u, r1 = t1 % 1000u;
    const uint32_t t0 = (r1 << 10) | (lo & 0x3FFu);
    const uint32_t q0 = t0 / 1000u;
    return ((uint64_t)q2 << 32) + ((uint64_t)q1 << 10) + q0;
}

/* Rounded (half away from zero) division by the tick rate (dt = 1/1000 s),
 * |x| <= 2^62 (K_i e, see above). */
static int64_t div_ticks(int64_t x)
{
    if (x >= 0) {
        return (int64_t)udiv_1000((uint64_t)x + WHEEL_PI_HALF_TICKS);
    }
    return -(int64_t)udiv_1000((uint64_t)0 - (uint64_t)x + WHEEL_PI_HALF_TICKS);
}

void wheel_pi_reset(wheel_pi_t *pi)
{
    pi->integral = 0;
    pi->saturated = false;
}

fx_t wheel_pi_step(wheel_pi_t *pi, const wheel_pi_params_t *params,
                   fx_t ref_radps, fx_t meas_radps)
{
    /* u_max <= 0 would make the saturation meaningless: treat as 0 V. */
    const int64_t u_max = params->u_max_v > 0 ? (int64_t)params->u_max_v * 65536 : 0;

    int64_t e = (int64_t)ref_radps - (int64_t)meas_radps;
    if (e > INT32_MAX) {
        e = INT32_MAX;
    } else if (e < -(int64_t)INT32_MAX) {
        e = -(int64_t)INT32_MAX;
    } else {
        /* fits int32 */
    }

    /* e is clamped to int32: both products are 32x32 -> 64 (SMULL) */
    const int32_t e32 = (int32_t)e;
    const int64_t u_p = (int64_t)params->kp_v_per_radps * e32;            /* Q32.32 V */
    int64_t i_new = pi->integral + div_ticks((int64_t)params->ki_v_per_rad * e32);
    if (i_new > u_max) {
        i_new = u_max;
    } else if (i_new < -u_max) {
        i_new = -u_max;
    } else {
        /* within the limit */
    }

    int64_t u = u_p + i_new;
    /* "saturated": the output the loop asked for (with the new integral)
     * was beyond the limit, whether or not the integrator hold brings the
     * final value back to exactly +-u_max. */
    pi->saturated = (u > u_max) || (u < -u_max);
    if ((u > u_max && e > 0) || (u < -u_max && e < 0)) {
        /* Conditional integration: the error pushes further into the limit,
         * so hold the integrator (it may still be pulled back below). */
        if ((e > 0 && i_new > pi->integral) || (e < 0 && i_new < pi->integral)) {
            i_new = pi->integral;
        }
        u = u_p + i_new;
    }
    pi->integral = i_new;

    if (u > u_max) {
        u = u_max;
    } else if (u < -u_max) {
        u = -u_max;
    } else {
        /* within the limit */
    }
    return q32_to_fx(u);
}
