/* SPDX-License-Identifier: MIT */
/*
 * aes_cmac.c - constant-time AES-128 (FIPS 197) and AES-CMAC (RFC 4493),
 * see aes_cmac.h.
 *
 * Bitsliced: the 16-byte state is held as eight 32-bit planes, plane b
 * holding bit b of every state byte, so every step is a fixed sequence of
 * AND/XOR/shift/rotate on whole words: no branch and no memory index
 * depends on the key or the data, and the S-box is a Boolean circuit (the
 * 113-gate circuit of Boyar and Peralta, "A depth-16 circuit for the AES
 * S-box", 2011), not a table. Byte (row r, column c) of the state, FIPS
 * index 4c + r, sits at bit 4r + c of its plane; bits 16..31 repeat bits
 * 0..15 ("periodic" planes), so a 32-bit rotation by 4 moves every row up
 * by one, which makes MixColumns a few rotations (one Thumb-2 operand each).
 *
 * Nothing here uses the heap, floating point or the C library, so the file
 * also builds alone (the tests compile it into their own programs).
 */
#include "aes_cmac.h"

#define AES128_ROUNDS 10u

/* The S-box of the bitsliced state (SubBytes on all 16 bytes at once). The
 * constant-time test swaps in a table-lookup variant with -DAES_CMAC_SBOX=...
 * to prove that it can see a leak; nothing else defines it. */
#ifndef AES_CMAC_SBOX
#define AES_CMAC_SBOX sub_bytes
#endif

/* ------------------------------------------------------------ helpers */

static uint32_t ror32(uint32_t x, unsigned n)
{
    return (x >> n) | (x << (32u - n));
}

static uint32_t load_le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static void store_le32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

/* Zero memory through a volatile pointer, so the stores are not dropped as
 * dead (key material on the stack and in cmac_key_wipe). */
static void wipe(void *p, size_t n)
{
    volatile uint8_t *v = (volatile uint8_t *)p;
    for (size_t i = 0u; i < n; i++) {
        v[i] = 0u;
    }
}

/* Exchange the bits of b at mask with the bits of a at mask << n. */
static void swapmove2(uint32_t *a, uint32_t *b, uint32_t mask, unsigned n)
{
    const uint32_t t = ((*a >> n) ^ *b) & mask;
    *b ^= t;
    *a ^= t << n;
}

/* Exchange the bits of x at mask with its bits at mask << n. */
static uint32_t swapmove1(uint32_t x, uint32_t mask, unsigned n)
{
    const uint32_t t = ((x >> n) ^ x) & mask;
    return x ^ t ^ (t << n);
}

/* ------------------------------------------------------------ bitslicing */

/*
 * 16 bytes -> 8 periodic planes. As a 128-bit index, bit b of byte r of
 * little-endian word c starts at word c, bit 8r + b: index bits
 * [c1 c0 | r1 r0 b2 b1 b0]. Two exchanges between words and two within
 * each word make it [b1 b0 | b2 r1 r0 c1 c0]: word b & 3 holds plane b in
 * its half b >> 2, at bit 4r + c.
 */
static void bytes_to_planes(uint32_t q[8], const uint8_t in[AES_BLOCK_BYTES])
{
    uint32_t x[4];
    for (unsigned c = 0u; c < 4u; c++) {
        x[c] = load_le32(&in[4u * c]);
    }
    swapmove2(&x[0], &x[1], 0x55555555u, 1u); /* c0 <-> b0 */
    swapmove2(&x[2], &x[3], 0x55555555u, 1u);
    swapmove2(&x[0], &x[2], 0x33333333u, 2u); /* c1 <-> b1 */
    swapmove2(&x[1], &x[3], 0x33333333u, 2u);
    for (unsigned j = 0u; j < 4u; j++) {
        uint32_t v = swapmove1(x[j], 0x00F000F0u, 4u); /* (r1 r0 b2) -> (r1 b2 r0) */
        v = swapmove1(v, 0x0000FF00u, 8u);             /* -> (b2 r1 r0) */
        q[j] = (v & 0x0000FFFFu) | (v << 16);
        q[j + 4u] = (v >> 16) | (v & 0xFFFF0000u);
    }
}

/* The inverse of bytes_to_planes (reads bits 0..15 of each plane). */
static void planes_to_bytes(uint8_t out[AES_BLOCK_BYTES], const uint32_t q[8])
{
    uint32_t x[4];
    for (unsigned j = 0u; j < 4u; j++) {
        uint32_t v = (q[j] & 0x0000FFFFu) | (q[j + 4u] << 16);
        v = swapmove1(v, 0x0000FF00u, 8u);
        x[j] = swapmove1(v, 0x00F000F0u, 4u);
    }
    swapmove2(&x[0], &x[2], 0x33333333u, 2u);
    swapmove2(&x[1], &x[3], 0x33333333u, 2u);
    swapmove2(&x[0], &x[1], 0x55555555u, 1u);
    swapmove2(&x[2], &x[3], 0x55555555u, 1u);
    for (unsigned c = 0u; c < 4u; c++) {
        store_le32(&out[4u * c], x[c]);
    }
}

/* ------------------------------------------------------------ rounds */

/*
 * SubBytes: the Boyar-Peralta circuit, 32 AND and 81 XOR/XNOR. Its input
 * U0..U7 is the byte from its most significant bit down, its output S0..S7
 * likewise: U0 = plane 7, ..., U7 = plane 0.
 */
static void sub_bytes(uint32_t q[8])
{
    const uint32_t u0 = q[7], u1 = q[6], u2 = q[5], u3 = q[4];
    const uint32_t u4 = q[3], u5 = q[2], u6 = q[1], u7 = q[0];

    /* top linear layer */
    const uint32_t t1 = u0 ^ u3, t2 = u0 ^ u5, t3 = u0 ^ u6, t4 = u3 ^ u5;
    const uint32_t t5 = u4 ^ u6, t6 = t1 ^ t5, t7 = u1 ^ u2, t8 = u7 ^ t6;
    const uint32_t t9 = u7 ^ t7, t10 = t6 ^ t7, t11 = u1 ^ u5, t12 = u2 ^ u5;
    const uint32_t t13 = t3 ^ t4, t14 = t6 ^ t11, t15 = t5 ^ t11, t16 = t5 ^ t12;
    const uint32_t t17 = t9 ^ t16, t18 = u3 ^ u7, t19 = t7 ^ t18, t20 = t1 ^ t19;
    const uint32_t t21 = u6 ^ u7, t22 = t7 ^ t21, t23 = t2 ^ t22, t24 = t2 ^ t10;
    const uint32_t t25 = t20 ^ t17, t26 = t3 ^ t16, t27 = t1 ^ t12;

    /* middle, non-linear: the inversion in GF(2^4)^2 */
    const uint32_t m1 = t13 & t6, m2 = t23 & t8, m3 = t14 ^ m1, m4 = t19 & u7;
    const uint32_t m5 = m4 ^ m1, m6 = t3 & t16, m7 = t22 & t9, m8 = t26 ^ m6;
    const uint32_t m9 = t20 & t17, m10 = m9 ^ m6, m11 = t1 & t15, m12 = t4 & t27;
    const uint32_t m13 = m12 ^ m11, m14 = t2 & t10, m15 = m14 ^ m11, m16 = m3 ^ m2;
    const uint32_t m17 = m5 ^ t24, m18 = m8 ^ m7, m19 = m10 ^ m15, m20 = m16 ^ m13;
    const uint32_t m21 = m17 ^ m15, m22 = m18 ^ m13, m23 = m19 ^ t25, m24 = m22 ^ m23;
    const uint32_t m25 = m22 & m20, m26 = m21 ^ m25, m27 = m20 ^ m21, m28 = m23 ^ m25;
    const uint32_t m29 = m28 & m27, m30 = m26 & m24, m31 = m20 & m23, m32 = m27 & m31;
    const uint32_t m33 = m27 ^ m25, m34 = m21 & m22, m35 = m24 & m34, m36 = m24 ^ m25;
    const uint32_t m37 = m21 ^ m29, m38 = m32 ^ m33, m39 = m23 ^ m30, m40 = m35 ^ m36;
    const uint32_t m41 = m38 ^ m40, m42 = m37 ^ m39, m43 = m37 ^ m38, m44 = m39 ^ m40;
    const uint32_t m45 = m42 ^ m41;
    const uint32_t m46 = m44 & t6, m47 = m40 & t8, m48 = m39 & u7, m49 = m43 & t16;
    const uint32_t m50 = m38 & t9, m51 = m37 & t17, m52 = m42 & t15, m53 = m45 & t27;
    const uint32_t m54 = m41 & t10, m55 = m44 & t13, m56 = m40 & t23, m57 = m39 & t19;
    const uint32_t m58 = m43 & t3, m59 = m38 & t22, m60 = m37 & t20, m61 = m42 & t1;
    const uint32_t m62 = m45 & t4, m63 = m41 & t2;

    /* bottom linear layer, with the affine constant 0x63 in the XNORs */
    const uint32_t l0 = m61 ^ m62, l1 = m50 ^ m56, l2 = m46 ^ m48, l3 = m47 ^ m55;
    const uint32_t l4 = m54 ^ m58, l5 = m49 ^ m61, l6 = m62 ^ l5, l7 = m46 ^ l3;
    const uint32_t l8 = m51 ^ m59, l9 = m52 ^ m53, l10 = m53 ^ l4, l11 = m60 ^ l2;
    const uint32_t l12 = m48 ^ m51, l13 = m50 ^ l0, l14 = m52 ^ m61, l15 = m55 ^ l1;
    const uint32_t l16 = m56 ^ l0, l17 = m57 ^ l1, l18 = m58 ^ l8, l19 = m63 ^ l4;
    const uint32_t l20 = l0 ^ l1, l21 = l1 ^ l7, l22 = l3 ^ l12, l23 = l18 ^ l2;
    const uint32_t l24 = l15 ^ l9, l25 = l6 ^ l10, l26 = l7 ^ l9, l27 = l8 ^ l10;
    const uint32_t l28 = l11 ^ l14, l29 = l11 ^ l17;

    q[7] = l6 ^ l24;
    q[6] = ~(l16 ^ l26);
    q[5] = ~(l19 ^ l28);
    q[4] = l6 ^ l21;
    q[3] = l20 ^ l22;
    q[2] = l25 ^ l29;
    q[1] = ~(l13 ^ l27);
    q[0] = ~(l6 ^ l23);
}

/* ShiftRows of one plane: row r (bits 4r..4r+3) rotates its columns by r:
 * rows 2 and 3 by two (swap the column pairs), then rows 1 and 3 by one. */
static uint32_t shift_rows_plane(uint32_t q)
{
    const uint32_t x = swapmove1(q, 0x33003300u, 2u);
    return (x & 0x0F0F0F0Fu) | ((x >> 1) & 0x70707070u) | ((x << 3) & 0x80808080u);
}

/* A round key plane, made periodic like the state's. */
static uint32_t round_key_plane(const uint16_t rk[8], unsigned b)
{
    return (uint32_t)rk[b] | ((uint32_t)rk[b] << 16);
}

/*
 * ShiftRows, MixColumns and AddRoundKey of rounds 1..9 in one pass, the
 * planes in locals (written out: GCC -O2 keeps loops over q[] in memory).
 * MixColumns: out_r = 2 s_r ^ 3 s_{r+1} ^ s_{r+2} ^ s_{r+3}
 *                   = 2 t_r ^ s_{r+1} ^ t_{r+2}, t = s ^ s_{r+1};
 * s_{r+1} of every row at once is the plane rotated by 4, t_{r+2} t
 * rotated by 8; doubling in GF(2^8) moves plane b to b + 1 and folds plane
 * 7 into planes 0, 1, 3, 4 (0x11B).
 */
static void shift_mix_add(uint32_t q[8], const uint16_t rk[8])
{
    const uint32_t x0 = shift_rows_plane(q[0]), x1 = shift_rows_plane(q[1]);
    const uint32_t x2 = shift_rows_plane(q[2]), x3 = shift_rows_plane(q[3]);
    const uint32_t x4 = shift_rows_plane(q[4]), x5 = shift_rows_plane(q[5]);
    const uint32_t x6 = shift_rows_plane(q[6]), x7 = shift_rows_plane(q[7]);
    const uint32_t s0 = ror32(x0, 4u), s1 = ror32(x1, 4u), s2 = ror32(x2, 4u), s3 = ror32(x3, 4u);
    const uint32_t s4 = ror32(x4, 4u), s5 = ror32(x5, 4u), s6 = ror32(x6, 4u), s7 = ror32(x7, 4u);
    const uint32_t t0 = x0 ^ s0, t1 = x1 ^ s1, t2 = x2 ^ s2, t3 = x3 ^ s3;
    const uint32_t t4 = x4 ^ s4, t5 = x5 ^ s5, t6 = x6 ^ s6, t7 = x7 ^ s7;
    q[0] = t7 ^ s0 ^ ror32(t0, 8u) ^ round_key_plane(rk, 0u);
    q[1] = t0 ^ t7 ^ s1 ^ ror32(t1, 8u) ^ round_key_plane(rk, 1u);
    q[2] = t1 ^ s2 ^ ror32(t2, 8u) ^ round_key_plane(rk, 2u);
    q[3] = t2 ^ t7 ^ s3 ^ ror32(t3, 8u) ^ round_key_plane(rk, 3u);
    q[4] = t3 ^ t7 ^ s4 ^ ror32(t4, 8u) ^ round_key_plane(rk, 4u);
    q[5] = t4 ^ s5 ^ ror32(t5, 8u) ^ round_key_plane(rk, 5u);
    q[6] = t5 ^ s6 ^ ror32(t6, 8u) ^ round_key_plane(rk, 6u);
    q[7] = t6 ^ s7 ^ ror32(t7, 8u) ^ round_key_plane(rk, 7u);
}

/* AddRoundKey, and the last round's ShiftRows + AddRoundKey. */
static void add_round_key(uint32_t q[8], const uint16_t rk[8])
{
    q[0] ^= round_key_plane(rk, 0u);
    q[1] ^= round_key_plane(rk, 1u);
    q[2] ^= round_key_plane(rk, 2u);
    q[3] ^= round_key_plane(rk, 3u);
    q[4] ^= round_key_plane(rk, 4u);
    q[5] ^= round_key_plane(rk, 5u);
    q[6] ^= round_key_plane(rk, 6u);
    q[7] ^= round_key_plane(rk, 7u);
}

static void shift_add(uint32_t q[8], const uint16_t rk[8])
{
    q[0] = shift_rows_plane(q[0]) ^ round_key_plane(rk, 0u);
    q[1] = shift_rows_plane(q[1]) ^ round_key_plane(rk, 1u);
    q[2] = shift_rows_plane(q[2]) ^ round_key_plane(rk, 2u);
    q[3] = shift_rows_plane(q[3]) ^ round_key_plane(rk, 3u);
    q[4] = shift_rows_plane(q[4]) ^ round_key_plane(rk, 4u);
    q[5] = shift_rows_plane(q[5]) ^ round_key_plane(rk, 5u);
    q[6] = shift_rows_plane(q[6]) ^ round_key_plane(rk, 6u);
    q[7] = shift_rows_plane(q[7]) ^ round_key_plane(rk, 7u);
}

/* ------------------------------------------------------------ AES-128 */

/* SubWord(RotWord(w)) of FIPS 197 5.2, through the bitsliced S-box (the
 * word's four bytes in the first column of a state). */
static uint32_t sub_rot_word(uint32_t w)
{
    uint8_t b[AES_BLOCK_BYTES] = {0u};
    uint32_t q[8];
    b[0] = (uint8_t)(w >> 16);
    b[1] = (uint8_t)(w >> 8);
    b[2] = (uint8_t)w;
    b[3] = (uint8_t)(w >> 24);
    bytes_to_planes(q, b);
    AES_CMAC_SBOX(q);
    planes_to_bytes(b, q);
    const uint32_t r = ((uint32_t)b[0] << 24) | ((uint32_t)b[1] << 16) | ((uint32_t)b[2] << 8) | b[3];
    wipe(b, sizeof b);
    wipe(q, sizeof q);
    return r;
}

void aes128_expand_key(aes128_key_t *out, const uint8_t key[AES128_KEY_BYTES])
{
    uint32_t w[4];
    uint8_t bytes[AES_BLOCK_BYTES];
    uint32_t q[8];
    uint32_t rcon = 0x01u;
    for (unsigned c = 0u; c < 4u; c++) {
        w[c] = ((uint32_t)key[4u * c] << 24) | ((uint32_t)key[4u * c + 1u] << 16) |
               ((uint32_t)key[4u * c + 2u] << 8) | key[4u * c + 3u];
    }
    for (unsigned round = 0u; round <= AES128_ROUNDS; round++) {
        if (round > 0u) {
            w[0] ^= sub_rot_word(w[3]) ^ (rcon << 24);
            w[1] ^= w[0];
            w[2] ^= w[1];
            w[3] ^= w[2];
            rcon = ((rcon << 1) ^ (0x11Bu & (0u - (rcon >> 7)))) & 0xFFu; /* public */
        }
        for (unsigned c = 0u; c < 4u; c++) {
            for (unsigned r = 0u; r < 4u; r++) {
                bytes[4u * c + r] = (uint8_t)(w[c] >> (24u - 8u * r));
            }
        }
        bytes_to_planes(q, bytes);
        for (unsigned b = 0u; b < 8u; b++) {
            out->rk[round][b] = (uint16_t)q[b];
        }
    }
    wipe(w, sizeof w);
    wipe(bytes, sizeof bytes);
    wipe(q, sizeof q);
}

uint32_t aes128_key_word(const aes128_key_t *key, unsigned i)
{
    if (i >= 4u * (AES128_ROUNDS + 1u)) {
        return 0u;
    }
    uint32_t q[8];
    uint8_t bytes[AES_BLOCK_BYTES];
    for (unsigned b = 0u; b < 8u; b++) {
        q[b] = key->rk[i / 4u][b];
    }
    planes_to_bytes(bytes, q);
    const uint8_t *p = &bytes[4u * (i % 4u)];
    const uint32_t w = ((uint32_t)p[0] << 24) | ((uint32_t)p[1] << 16) | ((uint32_t)p[2] << 8) | p[3];
    wipe(bytes, sizeof bytes);
    wipe(q, sizeof q);
    return w;
}

void aes128_encrypt_block(const aes128_key_t *key, const uint8_t in[AES_BLOCK_BYTES],
                          uint8_t out[AES_BLOCK_BYTES])
{
    uint32_t q[8];
    bytes_to_planes(q, in);
    add_round_key(q, key->rk[0]);
    for (unsigned round = 1u; round < AES128_ROUNDS; round++) {
        AES_CMAC_SBOX(q);
        shift_mix_add(q, key->rk[round]);
    }
    AES_CMAC_SBOX(q);
    shift_add(q, key->rk[AES128_ROUNDS]);
    planes_to_bytes(out, q); /* q is now the output block: nothing to wipe */
}

/* ------------------------------------------------------------ CMAC */

/* RFC 4493 2.3: out = in << 1, xor 0x87 when the bit shifted out was set
 * (a mask, not a branch: L is secret). */
static void cmac_double(uint8_t out[AES_BLOCK_BYTES], const uint8_t in[AES_BLOCK_BYTES])
{
    const uint8_t carry = (uint8_t)(0x87u & (0u - ((uint32_t)in[0] >> 7)));
    for (unsigned i = 0u; i + 1u < AES_BLOCK_BYTES; i++) {
        out[i] = (uint8_t)((uint32_t)in[i] << 1 | (uint32_t)in[i + 1u] >> 7);
    }
    out[AES_BLOCK_BYTES - 1u] = (uint8_t)(((uint32_t)in[AES_BLOCK_BYTES - 1u] << 1) ^ carry);
}

void cmac_key_init(cmac_key_t *out, const uint8_t key[AES128_KEY_BYTES])
{
    uint8_t l[AES_BLOCK_BYTES] = {0u};
    aes128_expand_key(&out->aes, key);
    aes128_encrypt_block(&out->aes, l, l);
    cmac_double(out->k1, l);
    cmac_double(out->k2, out->k1);
    wipe(l, sizeof l);
}

void cmac_compute(const cmac_key_t *key, const uint8_t *msg, size_t len, uint8_t tag[AES_BLOCK_BYTES])
{
    uint8_t x[AES_BLOCK_BYTES] = {0u};
    size_t off = 0u;
    /* every block but the last (msg is only indexed, never offset, so a
     * NULL msg with len 0 is fine) */
    while (len - off > AES_BLOCK_BYTES) {
        for (unsigned i = 0u; i < AES_BLOCK_BYTES; i++) {
            x[i] ^= msg[off + i];
        }
        aes128_encrypt_block(&key->aes, x, x);
        off += AES_BLOCK_BYTES;
    }
    /* the last block, 0..16 bytes: complete -> K1, else 10* padding -> K2
     * (the branch is on the public length only) */
    const size_t rem = len - off;
    const uint8_t *sub = rem == AES_BLOCK_BYTES ? key->k1 : key->k2;
    for (unsigned i = 0u; i < AES_BLOCK_BYTES; i++) {
        x[i] ^= sub[i];
        if (i < rem) {
            x[i] ^= msg[off + i];
        }
    }
    if (rem < AES_BLOCK_BYTES) {
        x[rem] ^= 0x80u;
    }
    aes128_encrypt_block(&key->aes, x, tag);
    wipe(x, sizeof x);
}

bool cmac_verify(const cmac_key_t *key, const uint8_t *msg, size_t len, const uint8_t *tag, size_t tag_len)
{
    if (tag_len < 1u || tag_len > AES_BLOCK_BYTES || tag == NULL) {
        return false;
    }
    uint8_t t[AES_BLOCK_BYTES];
    cmac_compute(key, msg, len, t);
    /* OR of the differences over all tag_len bytes, no early exit */
    uint32_t diff = 0u;
    for (size_t i = 0u; i < tag_len; i++) {
        diff |= (uint32_t)(t[i] ^ tag[i]);
    }
    wipe(t, sizeof t);
    /* diff in 0..255: diff - 1 wraps (bit 8 set) only for 0 */
    return ((diff - 1u) >> 8) & 1u;
}

void cmac_key_wipe(cmac_key_t *key)
{
    wipe(key, sizeof *key);
}
