/* SPDX-License-Identifier: MIT */
/*
 * fxmath.c - integer math of the core (see fxmath.h for the API summary).
 *
 * Integer only (no float/double): only 32x32->64 multiplies, shifts, adds,
 * CLZ and, in fx_div alone, one 64-bit integer division. Every function
 * states its input range, its maximum error over the whole range (asserted by
 * tests/c/test_fxmath.c against libm, densely) and why nothing overflows.
 *
 * Conventions: right shifts of negative signed values are arithmetic (GCC
 * and Clang document this implementation-defined behaviour); left shifts of
 * values that may be negative are done as multiplications or in unsigned
 * arithmetic, so UBSan's shift checks hold. Conversions of out-of-range
 * unsigned values to signed types are modular (GCC/Clang documented).
 *
 * Tables and the atan coefficients were produced by
 * tools/fxmath/gen_fxmath_tables.py; the test re-derives each table entry.
 */
#include "fxmath.h"

#include <stdbool.h>

/* 1/sqrt(t) at the midpoints of [1/4, 1) cut into 192 intervals of 1/256,
 * Q1.15 unsigned: entry i = round(2^15 / sqrt((64 + i + 0.5) / 256)).
 * Relative error of the guess over its interval <= 2^-8.5. */
const uint16_t fx_rsqrt_table[192] = {
    65281u, 64781u, 64292u, 63814u, 63347u, 62889u, 62442u, 62004u, 61575u, 61154u, 60742u, 60339u,
    59943u, 59555u, 59175u, 58801u, 58435u, 58075u, 57722u, 57376u, 57035u, 56700u, 56372u, 56049u,
    55731u, 55419u, 55112u, 54810u, 54513u, 54221u, 53933u, 53650u, 53371u, 53097u, 52826u, 52560u,
    52298u, 52040u, 51785u, 51535u, 51288u, 51044u, 50804u, 50567u, 50333u, 50103u, 49876u, 49652u,
    49430u, 49212u, 48997u, 48784u, 48574u, 48367u, 48163u, 47961u, 47761u, 47564u, 47370u, 47178u,
    46988u, 46800u, 46615u, 46432u, 46251u, 46072u, 45895u, 45720u, 45547u, 45376u, 45207u, 45040u,
    44875u, 44711u, 44550u, 44390u, 44232u, 44075u, 43920u, 43767u, 43615u, 43465u, 43316u, 43169u,
    43024u, 42879u, 42737u, 42595u, 42456u, 42317u, 42180u, 42044u, 41910u, 41776u, 41644u, 41514u,
    41384u, 41256u, 41129u, 41003u, 40878u, 40754u, 40631u, 40510u, 40390u, 40270u, 40152u, 40035u,
    39919u, 39803u, 39689u, 39576u, 39464u, 39352u, 39242u, 39133u, 39024u, 38916u, 38810u, 38704u,
    38599u, 38494u, 38391u, 38289u, 38187u, 38086u, 37986u, 37887u, 37788u, 37690u, 37593u, 37497u,
    37401u, 37307u, 37213u, 37119u, 37027u, 36935u, 36843u, 36753u, 36663u, 36573u, 36485u, 36397u,
    36309u, 36222u, 36136u, 36051u, 35966u, 35882u, 35798u, 35715u, 35632u, 35550u, 35469u, 35388u,
    35307u, 35228u, 35148u, 35070u, 34991u, 34914u, 34837u, 34760u, 34684u, 34608u, 34533u, 34458u,
    34384u, 34310u, 34237u, 34164u, 34092u, 34020u, 33949u, 33878u, 33807u, 33737u, 33668u, 33599u,
    33530u, 33461u, 33393u, 33326u, 33259u, 33192u, 33126u, 33060u, 32994u, 32929u, 32864u, 32800u,
};
/* 1/t at the midpoints of [1/2, 1) cut into 128 intervals of 1/256, Q1.15
 * unsigned: entry i = round(2^15 / ((128 + i + 0.5) / 256)); relative error
 * of the guess over its interval <= 2^-8.5. */
const uint16_t fx_recip_table[128] = {
    65281u, 64777u, 64281u, 63792u, 63310u, 62836u, 62369u, 61909u, 61455u, 61008u, 60568u, 60133u,
    59705u, 59283u, 58867u, 58457u, 58053u, 57654u, 57260u, 56872u, 56489u, 56111u, 55738u, 55370u,
    55007u, 54649u, 54295u, 53946u, 53601u, 53261u, 52925u, 52593u, 52265u, 51942u, 51622u, 51306u,
    50995u, 50686u, 50382u, 50081u, 49784u, 49490u, 49200u, 48913u, 48630u, 48349u, 48072u, 47798u,
    47528u, 47260u, 46995u, 46733u, 46474u, 46218u, 45965u, 45714u, 45467u, 45222u, 44979u, 44739u,
    44502u, 44267u, 44035u, 43805u, 43577u, 43352u, 43129u, 42908u, 42690u, 42474u, 42260u, 42048u,
    41838u, 41631u, 41425u, 41222u, 41020u, 40820u, 40623u, 40427u, 40233u, 40041u, 39851u, 39662u,
    39476u, 39291u, 39108u, 38926u, 38746u, 38568u, 38392u, 38217u, 38044u, 37872u, 37702u, 37533u,
    37366u, 37200u, 37036u, 36873u, 36712u, 36552u, 36393u, 36236u, 36080u, 35926u, 35772u, 35620u,
    35470u, 35320u, 35172u, 35026u, 34880u, 34735u, 34592u, 34450u, 34309u, 34169u, 34031u, 33893u,
    33757u, 33622u, 33487u, 33354u, 33222u, 33091u, 32961u, 32832u,
};


/* ------------------------------------------------------------ fx_mul */
/*
 * Range: any a, b. Error: |result - a*b/2^16| <= 0.5 LSB (round half up)
 * unless the exact result is outside [-32768, 32768), where it saturates.
 * Overflow: |a*b| <= 2^62 fits int64; adding 2^15 cannot overflow.
 */
fx_t fx_mul(fx_t a, fx_t b)
{
    int64_t p = ((int64_t)a * (int64_t)b + (1 << 15)) >> 16;
    if (p > INT32_MAX) {
        return INT32_MAX;
    }
    if (p < INT32_MIN) {
        return INT32_MIN;
    }
    return (fx_t)p;
}

/* ------------------------------------------------------------ fx_div */
/*
 * Range: any a, b != 0. Error: |result - a/b * 2^16| <= 0.5 LSB (ties away
 * from zero) unless saturated. b == 0 saturates by the sign of a.
 * Overflow: |a| << 16 <= 2^47, + |b|/2 < 2^48 in uint64.
 * Cost: one 64-bit unsigned division (__aeabi_uldivmod on ARM, an integer
 * helper); no hot path uses fx_div (see fx_recip32_norm).
 */
fx_t fx_div(fx_t a, fx_t b)
{
    uint64_t ua = a < 0 ? (uint64_t)0 - (uint64_t)(int64_t)a : (uint64_t)a;
    uint64_t ub = b < 0 ? (uint64_t)0 - (uint64_t)(int64_t)b : (uint64_t)b;
    bool neg = (a < 0) != (b < 0);
    uint64_t q;
    if (ub == 0u) {
        return a < 0 ? INT32_MIN : INT32_MAX;
    }
    q = ((ua << 16) + (ub >> 1)) / ub;
    if (neg) {
        return q >= (uint64_t)1 << 31 ? INT32_MIN : (fx_t)(-(int64_t)q);
    }
    return q > (uint64_t)INT32_MAX ? INT32_MAX : (fx_t)q;
}

/* ------------------------------------------------------------ fx_isqrt64 */
/*
 * Range: any x. Exact: returns r with r^2 <= x < (r+1)^2.
 * Method: fx_rsqrt64_norm gives sqrt(x) = (t32 * y >> 31) * 2^(1-h) to a
 * relative 2^-28 (at most 16 units off for x near 2^64, 0..2 units for
 * x < 2^58); the two loops then step to the exact floor, typically 0-2
 * iterations. Overflow: the estimate r0 <= 2^32 - 2 (R < 2^31), so r*r fits
 * uint64; x - r*r is only formed when r*r <= x; 2r < 2^33.
 */
uint32_t fx_isqrt64(uint64_t x)
{
    int h;
    uint32_t t32, y, big_r;
    uint64_t r;
    if (x == 0u) {
        return 0u;
    }
    y = fx_rsqrt64_norm(x, &h, &t32);
    big_r = (uint32_t)(((uint64_t)t32 * y) >> 31);   /* sqrt(t), Q1.31 */
    r = h >= 1 ? (uint64_t)(big_r >> (h - 1)) : (uint64_t)big_r << 1;
    while (r * r > x) {
        r--;
    }
    while (x - r * r > 2u * r) {                     /* (r+1)^2 <= x */
        r++;
    }
    return (uint32_t)r;
}

/* ------------------------------------------------------------ fx_sqrt */
/*
 * Range: x >= 0 (x < 0 returns 0). Exactly rounded: |result - sqrt(x/2^16)
 * 2^16| <= 0.5 LSB. sqrt of Q16.16 x is sqrt(x * 2^16) in Q16.16.
 * Overflow: x << 16 < 2^47; result <= sqrt(2^47) + 1 < 2^24.
 * Round to nearest: sqrt(X) >= r + 1/2 <=> X >= r^2 + r + 1/4 <=>
 * X - r^2 > r for integers.
 */
fx_t fx_sqrt(fx_t x)
{
    uint64_t big_x;
    uint32_t r;
    if (x <= 0) {
        return 0;
    }
    big_x = (uint64_t)x << 16;
    r = fx_isqrt64(big_x);
    if (big_x - (uint64_t)r * r > r) {
        r++;
    }
    return (fx_t)r;
}

/* ------------------------------------------------------------ fx_atan2 */
/* Q3.29 constants (int32 holds +-4): pi, pi/2, pi/4. */
#define PI_Q29 ((int32_t)1686629713)
#define HALF_PI_Q29 ((int32_t)843314857)
#define QUARTER_PI_Q29 ((int32_t)421657428)
/* tan(pi/8) = sqrt(2) - 1 in Q0.32. */
#define TAN_PI_8_Q32 ((uint64_t)1779033704u)
/* atan(t) = t P(t^2) on |t| <= tan(pi/8), P(x) = sum C_j x^j, Q1.31.
 * Near-minimax fit (tools/fxmath/gen_fxmath_tables.py): max |error| of the
 * polynomial with these quantised coefficients 3.6e-9 rad. */
#define ATAN_C0 ((int32_t)2147483445)
#define ATAN_C1 ((int32_t)-715803633)
#define ATAN_C2 ((int32_t)428679955)
#define ATAN_C3 ((int32_t)-295382361)
#define ATAN_C4 ((int32_t)166098382)

/*
 * Range: any int32 y, x. Result in [-FX_PI, FX_PI]; atan2(0,0) = 0.
 * Error: |result - atan2(y, x)| <= 0.5 LSB + 2e-8 rad = 7.65e-6 rad over the
 * whole input range (test: <= 0.5 LSB + 2e-8, exhaustive on |x|,|y| <= 300
 * plus millions of points on rays at every scale).
 * Method (paper eq. 14 is the quadrant logic; this is how arctan itself is
 * evaluated): reduce to the first octant, t0 = min/max in [0, 1]; if t0 >
 * tan(pi/8), use atan(t0) = pi/4 + atan((min - max)/(min + max)) so |t| <=
 * tan(pi/8) either way (the same single reciprocal, no division); atan(t) =
 * t P(t^2), degree-9 odd polynomial, Horner in Q1.31; octant/quadrant
 * unfolding in Q3.29; one rounding to Q16.16 at the end.
 * Error budget before that rounding: ratio 2^-29 relative + 2^-31, polynomial
 * 3.6e-9, Horner truncation ~1.5e-9, constants 2^-30: < 1e-8 rad.
 * Overflow: |num| <= tan(pi/8) den, so after normalising den into
 * [2^31, 2^32), |nn| < 2^31 and |nn * z| < 2^62; t^2 <= 0.172 fits Q0.32;
 * every Horner partial sum is in (-1, 1) (Q1.31); the angle is within
 * [-pi, pi] in Q3.29 (|pi 2^29| < 2^31).
 */
fx_t fx_atan2(int32_t y, int32_t x)
{
    uint32_t ax = x < 0 ? 0u - (uint32_t)x : (uint32_t)x;
    uint32_t ay = y < 0 ? 0u - (uint32_t)y : (uint32_t)y;
    bool swap = ay > ax;
    uint32_t mn = swap ? ax : ay;
    uint32_t mx = swap ? ay : ax;
    int64_t num;
    uint64_t den;
    int32_t angle = 0;                 /* Q3.29 */
    int32_t nn, t, acc;
    uint32_t dn, z, x2;
    int n, ez;

    if ((ax | ay) == 0u) {
        return 0;
    }
    if (((uint64_t)mn << 32) > (uint64_t)mx * TAN_PI_8_Q32) {
        num = (int64_t)mn - (int64_t)mx;         /* <= 0 */
        den = (uint64_t)mn + mx;                 /* < 2^33 */
        angle = QUARTER_PI_Q29;
    } else {
        num = (int64_t)mn;
        den = (uint64_t)mx;                      /* >= 1 */
    }
    n = fx_clz64(den) - 32;                      /* in [-1, 31] */
    if (n >= 0) {
        dn = (uint32_t)(den << n);
        nn = (int32_t)(num * ((int64_t)1 << n));
    } else {
        dn = (uint32_t)(den >> 1);
        nn = (int32_t)(num >> 1);
    }
    z = fx_recip32_norm(dn, &ez);                /* 1/dn = z 2^-62 */
    t = (int32_t)(((int64_t)nn * (int64_t)z) >> 31);          /* Q1.31 */
    x2 = (uint32_t)(((int64_t)t * t) >> 30);                  /* Q0.32 */
    acc = ATAN_C4;
    acc = ATAN_C3 + (int32_t)(((int64_t)acc * x2) >> 32);
    acc = ATAN_C2 + (int32_t)(((int64_t)acc * x2) >> 32);
    acc = ATAN_C1 + (int32_t)(((int64_t)acc * x2) >> 32);
    acc = ATAN_C0 + (int32_t)(((int64_t)acc * x2) >> 32);
    angle += (int32_t)(((int64_t)t * acc + ((int64_t)1 << 32)) >> 33); /* Q3.29 */
    if (swap) {
        angle = HALF_PI_Q29 - angle;
    }
    if (x < 0) {
        angle = PI_Q29 - angle;
    }
    if (y < 0) {
        angle = -angle;
    }
    return (fx_t)((angle + (1 << 12)) >> 13);
}

/* ------------------------------------------------------------ fx_wrap_angle */
#define TWO_PI_Q40 ((int64_t)6908435304715)   /* round(2 pi 2^40) */
#define PI_Q40 ((int64_t)3454217652358)       /* round(pi 2^40) */
#define INV_TWO_PI_Q48 ((int64_t)683565276)   /* round(2^48 / (2 pi 2^16)) */

/*
 * Range: any a. Result in [-FX_PI, FX_PI] = the Q16.16 values inside
 * (-pi, pi]. Error: |result - (a/2^16 mod 2 pi)| <= 0.5 LSB + 1e-9 rad, over
 * the whole int32 range (the mod taken into (-pi, pi]); 0 for a already in
 * range (fast path, the common case).
 * Method: k = round(a / 2 pi) with a Q0.48 reciprocal, r = a - k 2 pi in
 * Q24.40 (2 pi to 40 bits: error |k| 0.3 2^-40 < 2^-28 LSB), one fix-up
 * step when k was off by one at a +-pi boundary, then round to Q16.16.
 * Overflow: |a * INV| < 2^31 2^29.4; |a| 2^24 < 2^55; |k| <= 5216 so
 * |k * TWO_PI_Q40| < 2^55.2; all in int64.
 */
fx_t fx_wrap_angle(fx_t a)
{
    int64_t k, r;
    if (a >= -FX_PI && a <= FX_PI) {
        return a;
    }
    k = ((int64_t)a * INV_TWO_PI_Q48 + ((int64_t)1 << 47)) >> 48;
    r = (int64_t)a * ((int64_t)1 << 24) - k * TWO_PI_Q40;
    if (r > PI_Q40) {
        r -= TWO_PI_Q40;
    } else if (r <= -PI_Q40) {
        r += TWO_PI_Q40;
    } else {
        /* already in (-pi, pi] 2^40 */
    }
    /* r in (-pi, pi] 2^40 -> [-205887, 205887] after rounding */
    return (fx_t)((r + ((int64_t)1 << 23)) >> 24);
}

/* ------------------------------------------------------------ fx_sincos */
#define TURN_PER_RAD_Q32 ((uint64_t)44798133900177u) /* round(2^16/(2 pi) 2^32) */
#define HALF_PI_Q31 ((uint64_t)3373259426u)          /* round(pi/2 2^31) */
/* Taylor coefficients in Q1.31: sin: (-1)^k / (2k+1)!, cos: (-1)^k / (2k)!.
 * On [0, pi/4] the first omitted terms are theta^13/13! = 7e-12 and
 * theta^14/14! = 4e-13. */
#define SIN_S1 ((int32_t)-357913941)
#define SIN_S2 ((int32_t)17895697)
#define SIN_S3 ((int32_t)-426088)
#define SIN_S4 ((int32_t)5918)
#define SIN_S5 ((int32_t)-54)
#define COS_C1 ((int32_t)-1073741824)
#define COS_C2 ((int32_t)89478485)
#define COS_C3 ((int32_t)-2982616)
#define COS_C4 ((int32_t)53261)
#define COS_C5 ((int32_t)-592)
#define COS_C6 ((int32_t)4)

static inline int32_t horner_step(int32_t c, int32_t acc, uint32_t x)
{
    /* c + acc * x, acc Q1.31, x Q0.32: |acc * x| < 2^63 */
    return c + (int32_t)(((int64_t)acc * (int64_t)x) >> 32);
}

/*
 * Range: any angle. Results Q2.30 in [-2^30, 2^30]. Error: |sin_out/2^30 -
 * sin(angle/2^16)| <= 3e-9 (measured 1.8e-9) and the same for cos, over the whole int32 range.
 * Method: the phase in turns, p = angle / (2 pi 2^16) mod 1 in Q0.32
 * (computed exactly mod 2^32 from the low 64 bits of a 64x64 product, so
 * any angle works; error 0.75 2^-32 turn = 1.1e-9 rad); quadrant = top two
 * bits; reflect into [0, pi/4]; Taylor series of sin and cos (Horner in
 * Q1.31 with theta^2 in Q0.32); swap/negate back. Budget: phase 1.1e-9,
 * theta rounding 2.4e-10, polynomials + truncation < 1.5e-9, final rounding
 * 4.7e-10.
 * Overflow: theta <= pi/4 < 1 fits Q0.32; z * HALF_PI_Q31 < 2^29 2^31.7;
 * Horner partial sums in (-1, 1) Q1.31; theta * q < 2^63; results <= 2^30.
 */
void fx_sincos(fx_t angle, fx_unit_t *sin_out, fx_unit_t *cos_out)
{
    uint32_t p = (uint32_t)(((uint64_t)(int64_t)angle * TURN_PER_RAD_Q32 + 0x80000000u) >> 32);
    uint32_t quadrant = p >> 30;
    uint32_t f = p & 0x3FFFFFFFu;             /* fraction of the quadrant, Q0.30 */
    bool reflect = f > 0x20000000u;
    uint32_t zq = reflect ? 0x40000000u - f : f;   /* [0, 2^29] */
    uint32_t theta = (uint32_t)(((uint64_t)zq * HALF_PI_Q31 + ((uint64_t)1 << 28)) >> 29); /* Q0.32 */
    uint32_t x = (uint32_t)(((uint64_t)theta * theta) >> 32);                    /* Q0.32 */
    int32_t acc;
    int32_t s, c, sq, cq;

    acc = SIN_S5;
    acc = horner_step(SIN_S4, acc, x);
    acc = horner_step(SIN_S3, acc, x);
    acc = horner_step(SIN_S2, acc, x);
    acc = horner_step(SIN_S1, acc, x);
    acc = (int32_t)(((int64_t)acc * (int64_t)x) >> 32);  /* sin/theta - 1, Q1.31 */
    s = (int32_t)((theta + 2u) >> 2)
        + (int32_t)(((int64_t)theta * acc + ((int64_t)1 << 32)) >> 33);
    acc = COS_C6;
    acc = horner_step(COS_C5, acc, x);
    acc = horner_step(COS_C4, acc, x);
    acc = horner_step(COS_C3, acc, x);
    acc = horner_step(COS_C2, acc, x);
    acc = horner_step(COS_C1, acc, x);
    c = (int32_t)(1 << 30) + (int32_t)(((int64_t)acc * (int64_t)x + ((int64_t)1 << 32)) >> 33);

    sq = reflect ? c : s;     /* sin and cos of the angle within the quadrant */
    cq = reflect ? s : c;
    switch (quadrant) {
    case 0u: *sin_out = sq; *cos_out = cq; break;
    case 1u: *sin_out = cq; *cos_out = -sq; break;
    case 2u: *sin_out = -sq; *cos_out = -cq; break;
    default: *sin_out = -cq; *cos_out = sq; break;
    }
}
