/*
 * odometry.c - dead reckoning from the two wheel encoders, 1 kHz.
 *
 * Paper eqs. (1)-(2): v = (v_R + v_L)/2, omega = (v_R - v_L)/L, with
 * v_R = r theta_dot_R, v_L = r theta_dot_L.
 *
 * Encoder differences: the counters are free-running uint32_t; the per-tick
 * difference (count - last) mod 2^32 is read as a signed int32 (two's
 * complement by explicit arithmetic, not an implementation-defined cast), so
 * a wrap at 2^32 is invisible as long as a wheel turns less than 2^31 counts
 * per tick.
 *
 * Heading (exact): theta = theta0 + 2 pi r (sum dR - sum dL) / (cpr L).
 *   heading_num = ((sum dR - sum dL) * r_fx) mod turn_den,
 *   turn_den    = cpr * L_fx  (one full turn of the robot),
 * both exact integers (r_fx, L_fx the Q16.16 config values). heading_num is
 * converted to radians afresh every tick, so rounding never accumulates:
 *   f     = round(heading_num * 2^s / turn_den), s = 62 - bitlen(turn_den) >= 20
 *   angle = round(f * 2 pi 2^16 / 2^s)            (2 pi in Q4.60)
 * error <= 2 pi 2^16 2^-(s+1) + 0.5 LSB + 2^-44 < 0.7 LSB (1.1e-5 rad) of the
 * exact heading for the configured r and L; tested in test_odometry.c.
 *
 * Position (midpoint rule): each tick the robot moves
 *   ds = (dR + dL) pi r / cpr  along theta_mid = theta_prev + dtheta/2,
 * which is the arc's chord direction (for the 1 ms arcs the chord/arc length
 * difference dtheta^2/24 is < 1e-6 relative at 5 rad/s and is ignored).
 *   x_acc += round((dR + dL) cos(theta_mid) 2^-6)   [counts * 2^24, int64]
 * (cos in Q2.30 from fx_sincos). |term| <= 2^32 * 2^24 = 2^56 per tick.
 * odometry_params_valid() keeps cpr/r <= 2^25 per metre, so |x_acc| < 2^63
 * for any position inside the Q16.16 range (the accumulator saturates
 * beyond). Conversion: x_m = x0 + x_acc * k_pos / 2^64,
 *   k_pos = pi r / cpr * 2^56 (m per count-sum; 37 significant bits at the
 *   default 61440 counts, r = 0.05 m).
 *
 * Wheel speed: counts per 1 ms tick are few (78 at the 8 rad/s cruise,
 * 0.1 rad/s per count), so the estimate is a boxcar (moving average) over
 * the last N = ODOMETRY_SPEED_WINDOW = 8 ticks:
 *   speed = (count(k) - count(k - N)) 2 pi / (cpr N 1 ms)
 * i.e. the exact mean speed of the last 8 ms: resolution 0.0128 rad/s,
 * group delay N/2 = 4 ms, first zero of the response at 125 Hz. It is
 * computed as delta * k_speed / 2^32 with k_speed = 2 pi 1000 / (cpr N) 2^48.
 * The wheel PI (robot_config.h) has a 50 rad/s crossover, where 4 ms costs
 * 11 degrees of phase.
 */
#include "odometry.h"

#include <limits.h>
#include <stdint.h>
#include <string.h>

#include "fxmath.h"

/* 2 pi in Q4.60 = round(2 pi 2^60); also pi in Q3.61. */
#define TWO_PI_Q60 ((int64_t)7244019458077122842LL)
#define X_ACC_LIMIT (INT64_MAX - ((int64_t)1 << 57))

static uint64_t mag64(int64_t v)
{
    return v < 0 ? (uint64_t)0 - (uint64_t)v : (uint64_t)v;
}

int64_t odometry_mul_shr(int64_t a, int64_t b, unsigned s)
{
    const int neg = (a < 0) != (b < 0);
    const uint64_t ua = mag64(a), ub = mag64(b);
    const uint64_t a0 = ua & 0xFFFFFFFFu, a1 = ua >> 32;
    const uint64_t b0 = ub & 0xFFFFFFFFu, b1 = ub >> 32;
    const uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    const uint64_t mid = (p00 >> 32) + (p01 & 0xFFFFFFFFu) + (p10 & 0xFFFFFFFFu);
    uint64_t lo = (mid << 32) | (p00 & 0xFFFFFFFFu);
    uint64_t hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
    uint64_t res;

    if (s < 1u) {
        s = 1u;
    } else if (s > 126u) {
        s = 126u;
    }
    /* + 2^(s-1): round half away from zero on the magnitude. */
    if (s - 1u < 64u) {
        const uint64_t r = (uint64_t)1 << (s - 1u);
        const uint64_t lo2 = lo + r;
        hi += (lo2 < lo) ? 1u : 0u;
        lo = lo2;
    } else {
        hi += (uint64_t)1 << (s - 1u - 64u);
    }
    if (s < 64u) {
        if ((hi >> s) != 0u) {
            return neg ? -INT64_MAX : INT64_MAX;
        }
        res = (lo >> s) | (hi << (64u - s));
    } else if (s == 64u) {
        res = hi;
    } else {
        res = hi >> (s - 64u);
    }
    if (res > (uint64_t)INT64_MAX) {
        return neg ? -INT64_MAX : INT64_MAX;
    }
    return neg ? -(int64_t)res : (int64_t)res;
}

/* (a - b) mod 2^32 as a signed value in [-2^31, 2^31). */
static int32_t wrap_diff(uint32_t a, uint32_t b)
{
    const uint32_t d = a - b;
    if (d <= (uint32_t)INT32_MAX) {
        return (int32_t)d;
    }
    return -(int32_t)(~d) - 1;
}

static fx_t sat_fx(int64_t v)
{
    if (v > INT32_MAX) {
        return INT32_MAX;
    }
    if (v < INT32_MIN) {
        return INT32_MIN;
    }
    return (fx_t)v;
}

static int64_t sat_add_acc(int64_t acc, int64_t term)
{
    const int64_t s = acc + term; /* |acc| <= X_ACC_LIMIT, |term| <= 2^56: no overflow */
    if (s > X_ACC_LIMIT) {
        return X_ACC_LIMIT;
    }
    if (s < -X_ACC_LIMIT) {
        return -X_ACC_LIMIT;
    }
    return s;
}

/* Round-half-away division of a signed 64-bit value by 2^6 (Q2.30 -> Q24). */
static int64_t shr6_round(int64_t v)
{
    if (v >= 0) {
        return (v + 32) / 64;
    }
    return -((-v + 32) / 64);
}

static unsigned bitlen64(uint64_t v)
{
    unsigned n = 0;
    while (v != 0u) {
        v >>= 1;
        n++;
    }
    return n;
}

bool odometry_params_valid(const odometry_params_t *params)
{
    if (params == NULL) {
        return false;
    }
    if (params->wheel_radius_m <= 0 || params->wheel_radius_m > FX_ONE) {
        return false;
    }
    if (params->wheel_base_m <= 0 || params->wheel_base_m > 16 * FX_ONE) {
        return false;
    }
    if (params->counts_per_rev < 1u || params->counts_per_rev > ((uint32_t)1 << 22)) {
        return false;
    }
    /* cpr / r <= 2^25 per metre: cpr * 2^16 <= r_fx * 2^25 */
    if ((uint64_t)params->counts_per_rev * 65536u >
        (uint64_t)(uint32_t)params->wheel_radius_m << 25) {
        return false;
    }
    return true;
}

/* Heading of the current heading_num in Q16.16, wrapped to (-pi, pi]. */
static fx_t heading_from_num(const odometry_t *odo, int64_t num)
{
    const unsigned s = odo->frac_shift;
    const int64_t f = ((num << s) + odo->turn_den / 2) / odo->turn_den; /* [0, 2^s] */
    int64_t a = (int64_t)odo->theta0_rad + odometry_mul_shr(f, TWO_PI_Q60, 60u + s - 16u);
    if (a > FX_PI) {
        a -= FX_TWO_PI;
    }
    if (a > FX_PI) {
        a -= FX_TWO_PI;
    }
    /* FX_TWO_PI = 2 FX_PI + 1 (both rounded): the one value -FX_PI that the
     * subtraction can produce is outside (-pi, pi]; it is pi within 1 LSB. */
    if (a <= -FX_PI) {
        a = FX_PI;
    }
    return (fx_t)a;
}

static void rebase(odometry_t *odo)
{
    odo->x0_m = odo->x_m;
    odo->y0_m = odo->y_m;
    odo->theta0_rad = odo->theta_rad;
    odo->x_acc = 0;
    odo->y_acc = 0;
    odo->heading_num = 0;
    odo->diff_counts = 0;
}

static void derive(odometry_t *odo, const odometry_params_t *p)
{
    const uint32_t cpr = p->counts_per_rev;
    odo->turn_den = (int64_t)cpr * p->wheel_base_m;
    odo->frac_shift = (uint8_t)(62u - bitlen64((uint64_t)odo->turn_den));
    /* pi r 2^56: r_fx * (2 pi 2^60) / 2^21 = r * pi * 2^56 */
    odo->k_pos = (odometry_mul_shr(p->wheel_radius_m, TWO_PI_Q60, 21u) + cpr / 2u) / cpr;
    /* 2 pi 1000 2^48 / (cpr N) = (2 pi 2^60) * 1000 / 2^12 / (cpr N) */
    odo->k_speed = (odometry_mul_shr(TWO_PI_Q60, 1000, 12u) + (cpr * ODOMETRY_SPEED_WINDOW) / 2u) /
                   ((int64_t)cpr * ODOMETRY_SPEED_WINDOW);
    odo->derived_for = *p;
    odo->derived_valid = true;
}

void odometry_init(odometry_t *odo, uint32_t count_r, uint32_t count_l)
{
    unsigned i;
    memset(odo, 0, sizeof(*odo));
    odo->last_r = count_r;
    odo->last_l = count_l;
    for (i = 0; i < ODOMETRY_SPEED_WINDOW; i++) {
        odo->hist_r[i] = count_r;
        odo->hist_l[i] = count_l;
    }
    odo->turn_den = 1; /* until the first update derives the real constants */
}

void odometry_set_pose(odometry_t *odo, fx_t x_m, fx_t y_m, fx_t theta_rad)
{
    odo->x0_m = x_m;
    odo->y0_m = y_m;
    odo->theta0_rad = fx_wrap_angle(theta_rad);
    odo->x_acc = 0;
    odo->y_acc = 0;
    odo->heading_num = 0;
    odo->diff_counts = 0;
    odo->x_m = x_m;
    odo->y_m = y_m;
    odo->theta_rad = odo->theta0_rad;
}

void odometry_update(odometry_t *odo, const odometry_params_t *params,
                     uint32_t count_r, uint32_t count_l)
{
    if (!odo->derived_valid || memcmp(&odo->derived_for, params, sizeof(*params)) != 0) {
        if (odo->derived_valid) {
            rebase(odo); /* geometry changed: keep the pose, restart the sums */
        }
        derive(odo, params);
    }

    const int32_t d_r = wrap_diff(count_r, odo->last_r);
    const int32_t d_l = wrap_diff(count_l, odo->last_l);
    odo->last_r = count_r;
    odo->last_l = count_l;

    /* --- heading, exact: |d_r - d_l| <= 2^32, * r_fx <= 2^16 -> < 2^49 */
    const fx_t theta_prev = odo->theta_rad;
    const int64_t dd = (int64_t)d_r - (int64_t)d_l;
    odo->diff_counts += dd;
    int64_t h = odo->heading_num + dd * odo->derived_for.wheel_radius_m;
    if (h >= odo->turn_den || h < 0) {
        h %= odo->turn_den;
        if (h < 0) {
            h += odo->turn_den;
        }
    }
    odo->heading_num = h;
    odo->theta_rad = heading_from_num(odo, h);

    /* --- position: midpoint heading. Difference of two wrapped angles is in
     * (-2 pi, 2 pi); bring it to (-pi, pi] before halving. */
    int64_t dth = (int64_t)odo->theta_rad - (int64_t)theta_prev;
    if (dth > FX_PI) {
        dth -= FX_TWO_PI;
    } else if (dth <= -FX_PI) {
        dth += FX_TWO_PI;
    }
    const fx_t theta_mid = fx_wrap_angle((fx_t)((int64_t)theta_prev + dth / 2));
    const int64_t sum = (int64_t)d_r + (int64_t)d_l;
    if (sum != 0) {
        fx_unit_t s_mid, c_mid;
        fx_sincos(theta_mid, &s_mid, &c_mid);
        odo->x_acc = sat_add_acc(odo->x_acc, shr6_round(sum * c_mid));
        odo->y_acc = sat_add_acc(odo->y_acc, shr6_round(sum * s_mid));
    }
    odo->x_m = sat_fx((int64_t)odo->x0_m + odometry_mul_shr(odo->x_acc, odo->k_pos, 64u));
    odo->y_m = sat_fx((int64_t)odo->y0_m + odometry_mul_shr(odo->y_acc, odo->k_pos, 64u));

    /* --- wheel speeds: boxcar over the last N ticks. hist[idx] holds the
     * count of N ticks ago. */
    const unsigned idx = odo->hist_idx;
    const int32_t w_r = wrap_diff(count_r, odo->hist_r[idx]);
    const int32_t w_l = wrap_diff(count_l, odo->hist_l[idx]);
    odo->hist_r[idx] = count_r;
    odo->hist_l[idx] = count_l;
    odo->hist_idx = (uint8_t)((idx + 1u) & (ODOMETRY_SPEED_WINDOW - 1u));
    odo->wheel_speed_r_radps = sat_fx(odometry_mul_shr(w_r, odo->k_speed, 32u));
    odo->wheel_speed_l_radps = sat_fx(odometry_mul_shr(w_l, odo->k_speed, 32u));

    /* --- eqs. (1)-(2): v = r (wR + wL) / 2, omega = r (wR - wL) / L.
     * r_fx * (sum of two Q16.16) <= 2^16 * 2^32: Q32.32, fits int64. */
    const int64_t r_fx = odo->derived_for.wheel_radius_m;
    const int64_t ws = (int64_t)odo->wheel_speed_r_radps + odo->wheel_speed_l_radps;
    const int64_t wd = (int64_t)odo->wheel_speed_r_radps - odo->wheel_speed_l_radps;
    odo->v_mps = sat_fx(odometry_mul_shr(r_fx, ws, 17u));
    odo->omega_radps = sat_fx((r_fx * wd) / odo->derived_for.wheel_base_m);
}
