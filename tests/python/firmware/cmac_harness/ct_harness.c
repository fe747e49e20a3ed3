/* SPDX-License-Identifier: MIT */
/*
 * ct_harness.c - the constant-time check of test_firmware_cmac_constant_time.py:
 * the key, the expected tag and an AES input block are marked undefined for
 * valgrind's memcheck (VALGRIND_MAKE_MEM_UNDEFINED: "secret"), so memcheck
 * reports every conditional branch and every memory address that depends on
 * them. Only the final results are marked defined before they are checked
 * against RFC 4493 / FIPS 197, so the run also proves the code computed the
 * right thing. Exit 0 when every result is right, 1 otherwise; memcheck's
 * own verdict is its --error-exitcode.
 *
 * Built from firmware/core/src/aes_cmac.c as it is, included here; with
 * -DCT_LEAKY_SBOX the harness (never the product) swaps in a table-lookup
 * S-box through the AES_CMAC_SBOX hook, to prove memcheck sees such a leak;
 * with -DCT_LEAKY_COMPARE it also compares the secret expected tag itself
 * with memcmp (early exit), to prove the tag's marking is seen.
 */
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <valgrind/memcheck.h>

#ifdef CT_LEAKY_SBOX
static void leaky_sub_bytes(uint32_t q[8]);
#define AES_CMAC_SBOX leaky_sub_bytes
#endif

#include "aes_cmac.c"

#ifdef CT_LEAKY_SBOX
static uint8_t leaky_table[256];

/* SubBytes by table: the S-box values as the bitsliced circuit gives them,
 * looked up with the secret byte as index (what the product must not do). */
static void leaky_sub_bytes(uint32_t q[8])
{
    uint8_t b[AES_BLOCK_BYTES];
    planes_to_bytes(b, q);
    for (unsigned i = 0u; i < AES_BLOCK_BYTES; i++) {
        b[i] = leaky_table[b[i]];
    }
    bytes_to_planes(q, b);
}

static void leaky_table_fill(void)
{
    for (unsigned x = 0u; x < 256u; x += AES_BLOCK_BYTES) {
        uint8_t b[AES_BLOCK_BYTES];
        uint32_t q[8];
        for (unsigned i = 0u; i < AES_BLOCK_BYTES; i++) {
            b[i] = (uint8_t)(x + i);
        }
        bytes_to_planes(q, b);
        sub_bytes(q);
        planes_to_bytes(b, q);
        memcpy(&leaky_table[x], b, AES_BLOCK_BYTES);
    }
}
#endif

static int fails;

static void check(int ok, const char *what)
{
    VALGRIND_MAKE_MEM_DEFINED(&ok, sizeof ok);
    if (!ok) {
        fprintf(stderr, "ct_harness: wrong result: %s\n", what);
        fails++;
    }
}

int main(void)
{
#ifdef CT_LEAKY_SBOX
    leaky_table_fill();
#endif
    static const uint8_t rfc_key[16] = {0x2b, 0x7e, 0x15, 0x16, 0x28, 0xae, 0xd2, 0xa6,
                                        0xab, 0xf7, 0x15, 0x88, 0x09, 0xcf, 0x4f, 0x3c};
    static const uint8_t msg[40] = {
        0x6b, 0xc1, 0xbe, 0xe2, 0x2e, 0x40, 0x9f, 0x96, 0xe9, 0x3d, 0x7e, 0x11, 0x73, 0x93,
        0x17, 0x2a, 0xae, 0x2d, 0x8a, 0x57, 0x1e, 0x03, 0xac, 0x9c, 0x9e, 0xb7, 0x6f, 0xac,
        0x45, 0xaf, 0x8e, 0x51, 0x30, 0xc8, 0x1c, 0x46, 0xa3, 0x5c, 0xe4, 0x11};
    static const uint8_t tag40[16] = {0xdf, 0xa6, 0x67, 0x47, 0xde, 0x9a, 0xe6, 0x30,
                                      0x30, 0xca, 0x32, 0x61, 0x14, 0x97, 0xc8, 0x27};
    static const uint8_t fips_key[16] = {0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07,
                                         0x08, 0x09, 0x0a, 0x0b, 0x0c, 0x0d, 0x0e, 0x0f};
    static const uint8_t fips_pt[16] = {0x00, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77,
                                        0x88, 0x99, 0xaa, 0xbb, 0xcc, 0xdd, 0xee, 0xff};
    static const uint8_t fips_ct[16] = {0x69, 0xc4, 0xe0, 0xd8, 0x6a, 0x7b, 0x04, 0x30,
                                        0xd8, 0xcd, 0xb7, 0x80, 0x70, 0xb4, 0xc5, 0x5a};

    /* the key schedule and CMAC subkeys of a secret key */
    uint8_t key[16];
    memcpy(key, rfc_key, sizeof key);
    VALGRIND_MAKE_MEM_UNDEFINED(key, sizeof key);
    cmac_key_t ck;
    cmac_key_init(&ck, key);

    /* verification of a secret expected tag over public messages of the
     * command length (15 bytes: one padded block) and of 40 bytes, with
     * right and wrong tags, full and truncated */
    for (size_t n = 1u; n <= 16u; n++) {
        uint8_t expect[16];
        memcpy(expect, tag40, sizeof expect);
        VALGRIND_MAKE_MEM_UNDEFINED(expect, sizeof expect);
        const bool good = cmac_verify(&ck, msg, sizeof msg, expect, n);
        expect[n - 1u] ^= 0x01u;
        const bool bad = cmac_verify(&ck, msg, sizeof msg, expect, n);
        VALGRIND_MAKE_MEM_DEFINED(&good, sizeof good);
        VALGRIND_MAKE_MEM_DEFINED(&bad, sizeof bad);
        check(good && !bad, "cmac_verify of the RFC 4493 40-byte example");
#ifdef CT_LEAKY_COMPARE
        uint8_t t40[16];
        cmac_compute(&ck, msg, sizeof msg, t40);
        check(memcmp(t40, expect, n) != 0, "memcmp of the flipped tag");
#endif
    }
    uint8_t t15[16];
    cmac_compute(&ck, msg, 15u, t15);
    const bool v15 = cmac_verify(&ck, msg, 15u, t15, 4u);
    VALGRIND_MAKE_MEM_DEFINED(&v15, sizeof v15);
    check(v15, "cmac_verify of its own tag over 15 bytes");

    /* a secret block under a secret key */
    aes128_key_t ak;
    uint8_t block[16], out[16];
    memcpy(key, fips_key, sizeof key);
    memcpy(block, fips_pt, sizeof block);
    VALGRIND_MAKE_MEM_UNDEFINED(key, sizeof key);
    VALGRIND_MAKE_MEM_UNDEFINED(block, sizeof block);
    aes128_expand_key(&ak, key);
    aes128_encrypt_block(&ak, block, out);
    VALGRIND_MAKE_MEM_DEFINED(out, sizeof out);
    check(memcmp(out, fips_ct, sizeof out) == 0, "FIPS 197 C.1 block");

    cmac_key_wipe(&ck);
    printf("ct_harness: %d wrong\n", fails);
    return fails == 0 ? 0 : 1;
}
