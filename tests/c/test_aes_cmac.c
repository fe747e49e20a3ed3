/* SPDX-License-Identifier: MIT */
/*
 * test_aes_cmac.c - aes_cmac.c against the published vectors: FIPS 197
 * Appendix C.1 (AES-128) and A.1 (the 44 key expansion words), RFC 4493
 * section 4 (L, K1, K2 and the four examples of 0, 16, 40 and 64 bytes);
 * then what the command authentication relies on: a truncated tag of 1..16
 * bytes verifies, every single-bit flip of the tag or of the message is
 * rejected, tag lengths 0 and 17 are refused, encryption works in place and
 * the key wipe clears the whole struct. The random comparison against the
 * cryptography package and the constant-time check are in
 * tests/python/firmware/test_firmware_cmac_*.py.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "aes_cmac.h"

static const uint8_t rfc_key[16] = {0x2b, 0x7e, 0x15, 0x16, 0x28, 0xae, 0xd2, 0xa6,
                                    0xab, 0xf7, 0x15, 0x88, 0x09, 0xcf, 0x4f, 0x3c};

/* RFC 4493 section 4: the 64-byte message; the examples take its first 0, 16, 40, 64 bytes */
static const uint8_t rfc_msg[64] = {
    0x6b, 0xc1, 0xbe, 0xe2, 0x2e, 0x40, 0x9f, 0x96, 0xe9, 0x3d, 0x7e, 0x11, 0x73, 0x93, 0x17, 0x2a,
    0xae, 0x2d, 0x8a, 0x57, 0x1e, 0x03, 0xac, 0x9c, 0x9e, 0xb7, 0x6f, 0xac, 0x45, 0xaf, 0x8e, 0x51,
    0x30, 0xc8, 0x1c, 0x46, 0xa3, 0x5c, 0xe4, 0x11, 0xe5, 0xfb, 0xc1, 0x19, 0x1a, 0x0a, 0x52, 0xef,
    0xf6, 0x9f, 0x24, 0x45, 0xdf, 0x4f, 0x9b, 0x17, 0xad, 0x2b, 0x41, 0x7b, 0xe6, 0x6c, 0x37, 0x10};

typedef struct {
    size_t len;
    uint8_t tag[16];
} rfc_example_t;

static const rfc_example_t rfc_examples[4] = {
    {0u, {0xbb, 0x1d, 0x69, 0x29, 0xe9, 0x59, 0x37, 0x28, 0x7f, 0xa3, 0x7d, 0x12, 0x9b, 0x75, 0x67, 0x46}},
    {16u, {0x07, 0x0a, 0x16, 0xb4, 0x6b, 0x4d, 0x41, 0x44, 0xf7, 0x9b, 0xdd, 0x9d, 0xd0, 0x4a, 0x28, 0x7c}},
    {40u, {0xdf, 0xa6, 0x67, 0x47, 0xde, 0x9a, 0xe6, 0x30, 0x30, 0xca, 0x32, 0x61, 0x14, 0x97, 0xc8, 0x27}},
    {64u, {0x51, 0xf0, 0xbe, 0xbf, 0x7e, 0x3b, 0x9d, 0x92, 0xfc, 0x49, 0x74, 0x17, 0x79, 0x36, 0x3c, 0xfe}},
};

static void test_fips197_c1_aes128_encrypts_the_example_block(void **state)
{
    (void)state;
    static const uint8_t key[16] = {0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07,
                                    0x08, 0x09, 0x0a, 0x0b, 0x0c, 0x0d, 0x0e, 0x0f};
    static const uint8_t pt[16] = {0x00, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77,
                                   0x88, 0x99, 0xaa, 0xbb, 0xcc, 0xdd, 0xee, 0xff};
    static const uint8_t ct[16] = {0x69, 0xc4, 0xe0, 0xd8, 0x6a, 0x7b, 0x04, 0x30,
                                   0xd8, 0xcd, 0xb7, 0x80, 0x70, 0xb4, 0xc5, 0x5a};
    aes128_key_t k;
    uint8_t out[16];
    aes128_expand_key(&k, key);
    aes128_encrypt_block(&k, pt, out);
    assert_memory_equal(out, ct, 16);
}

static void test_fips197_a1_key_expansion_words_w0_to_w43(void **state)
{
    (void)state;
    static const uint32_t w[44] = {
        0x2b7e1516u, 0x28aed2a6u, 0xabf71588u, 0x09cf4f3cu, 0xa0fafe17u, 0x88542cb1u, 0x23a33939u,
        0x2a6c7605u, 0xf2c295f2u, 0x7a96b943u, 0x5935807au, 0x7359f67fu, 0x3d80477du, 0x4716fe3eu,
        0x1e237e44u, 0x6d7a883bu, 0xef44a541u, 0xa8525b7fu, 0xb671253bu, 0xdb0bad00u, 0xd4d1c6f8u,
        0x7c839d87u, 0xcaf2b8bcu, 0x11f915bcu, 0x6d88a37au, 0x110b3efdu, 0xdbf98641u, 0xca0093fdu,
        0x4e54f70eu, 0x5f5fc9f3u, 0x84a64fb2u, 0x4ea6dc4fu, 0xead27321u, 0xb58dbad2u, 0x312bf560u,
        0x7f8d292fu, 0xac7766f3u, 0x19fadc21u, 0x28d12941u, 0x575c006eu, 0xd014f9a8u, 0xc9ee2589u,
        0xe13f0cc8u, 0xb6630ca6u};
    aes128_key_t k;
    aes128_expand_key(&k, rfc_key);
    for (unsigned i = 0u; i < 44u; i++) {
        assert_int_equal(aes128_key_word(&k, i), w[i]);
    }
    assert_int_equal(aes128_key_word(&k, 44u), 0u);
}

static void test_rfc4493_subkeys_l_k1_k2(void **state)
{
    (void)state;
    static const uint8_t l[16] = {0x7d, 0xf7, 0x6b, 0x0c, 0x1a, 0xb8, 0x99, 0xb3,
                                  0x3e, 0x42, 0xf0, 0x47, 0xb9, 0x1b, 0x54, 0x6f};
    static const uint8_t k1[16] = {0xfb, 0xee, 0xd6, 0x18, 0x35, 0x71, 0x33, 0x66,
                                   0x7c, 0x85, 0xe0, 0x8f, 0x72, 0x36, 0xa8, 0xde};
    static const uint8_t k2[16] = {0xf7, 0xdd, 0xac, 0x30, 0x6a, 0xe2, 0x66, 0xcc,
                                   0xf9, 0x0b, 0xc1, 0x1e, 0xe4, 0x6d, 0x51, 0x3b};
    cmac_key_t k;
    uint8_t zero[16] = {0u}, out[16];
    cmac_key_init(&k, rfc_key);
    aes128_encrypt_block(&k.aes, zero, out);
    assert_memory_equal(out, l, 16);
    assert_memory_equal(k.k1, k1, 16);
    assert_memory_equal(k.k2, k2, 16);
}

static void test_rfc4493_examples_len_0_16_40_64(void **state)
{
    (void)state;
    cmac_key_t k;
    cmac_key_init(&k, rfc_key);
    for (unsigned e = 0u; e < 4u; e++) {
        uint8_t tag[16];
        memset(tag, 0xA5, sizeof tag);
        cmac_compute(&k, rfc_msg, rfc_examples[e].len, tag);
        assert_memory_equal(tag, rfc_examples[e].tag, 16);
        assert_true(cmac_verify(&k, rfc_msg, rfc_examples[e].len, rfc_examples[e].tag, 16u));
    }
    /* len 0 takes a NULL message */
    uint8_t tag[16];
    cmac_compute(&k, NULL, 0u, tag);
    assert_memory_equal(tag, rfc_examples[0].tag, 16);
    assert_true(cmac_verify(&k, NULL, 0u, rfc_examples[0].tag, 16u));
}

/* The first tag_len bytes decide: what follows them in the buffer is not read. */
static void test_verify_accepts_every_truncation_1_to_16_whatever_follows(void **state)
{
    (void)state;
    cmac_key_t k;
    cmac_key_init(&k, rfc_key);
    for (unsigned e = 0u; e < 4u; e++) {
        for (size_t n = 1u; n <= 16u; n++) {
            uint8_t buf[16];
            memcpy(buf, rfc_examples[e].tag, 16);
            for (size_t i = n; i < 16u; i++) {
                buf[i] ^= 0xFFu;
            }
            assert_true(cmac_verify(&k, rfc_msg, rfc_examples[e].len, buf, n));
        }
    }
}

static void test_verify_rejects_every_single_bit_flip_of_the_tag_at_every_length(void **state)
{
    (void)state;
    cmac_key_t k;
    cmac_key_init(&k, rfc_key);
    for (unsigned e = 0u; e < 4u; e++) {
        for (size_t n = 1u; n <= 16u; n++) {
            for (size_t bit = 0u; bit < 8u * n; bit++) {
                uint8_t buf[16];
                memcpy(buf, rfc_examples[e].tag, 16);
                buf[bit / 8u] ^= (uint8_t)(1u << (bit % 8u));
                assert_false(cmac_verify(&k, rfc_msg, rfc_examples[e].len, buf, n));
            }
        }
    }
}

/* Every bit of every example message, against the full tag and the 4-byte
 * tag of docs/security.md (a chance 2^-32 collision would show at once and
 * stay: the vectors are fixed). */
static void test_verify_rejects_every_single_bit_flip_of_the_message(void **state)
{
    (void)state;
    cmac_key_t k;
    cmac_key_init(&k, rfc_key);
    for (unsigned e = 1u; e < 4u; e++) {
        const size_t len = rfc_examples[e].len;
        for (size_t bit = 0u; bit < 8u * len; bit++) {
            uint8_t m[64];
            memcpy(m, rfc_msg, len);
            m[bit / 8u] ^= (uint8_t)(1u << (bit % 8u));
            assert_false(cmac_verify(&k, m, len, rfc_examples[e].tag, 16u));
            assert_false(cmac_verify(&k, m, len, rfc_examples[e].tag, 4u));
        }
    }
    /* a message one byte longer or shorter than the one signed */
    assert_false(cmac_verify(&k, rfc_msg, 15u, rfc_examples[1].tag, 4u));
    assert_false(cmac_verify(&k, rfc_msg, 17u, rfc_examples[1].tag, 4u));
}

static void test_verify_refuses_tag_len_0_and_17_and_a_null_tag(void **state)
{
    (void)state;
    cmac_key_t k;
    cmac_key_init(&k, rfc_key);
    uint8_t buf[17];
    memcpy(buf, rfc_examples[2].tag, 16);
    buf[16] = 0u;
    assert_true(cmac_verify(&k, rfc_msg, 40u, buf, 16u));
    assert_false(cmac_verify(&k, rfc_msg, 40u, buf, 0u));
    assert_false(cmac_verify(&k, rfc_msg, 40u, buf, 17u));
    assert_false(cmac_verify(&k, rfc_msg, 40u, buf, (size_t)-1));
    assert_false(cmac_verify(&k, rfc_msg, 40u, NULL, 4u));
}

static void test_encrypt_in_place_equals_separate_buffers(void **state)
{
    (void)state;
    aes128_key_t k;
    aes128_expand_key(&k, rfc_key);
    uint8_t block[16], out[16];
    memcpy(block, rfc_msg, 16);
    aes128_encrypt_block(&k, block, out);
    aes128_encrypt_block(&k, block, block);
    assert_memory_equal(block, out, 16);
    /* and the input of the separate call was left as it was */
    uint8_t again[16];
    memcpy(again, rfc_msg, 16);
    aes128_encrypt_block(&k, again, again);
    assert_memory_equal(again, out, 16);
}

/* Chained blocks: a 32-byte message is CBC-MAC over the first block then the
 * second xor K1 (RFC 4493 2.4), rebuilt here from aes128_encrypt_block. */
static void test_two_block_message_is_cbc_of_first_block_then_last_xor_k1(void **state)
{
    (void)state;
    cmac_key_t k;
    cmac_key_init(&k, rfc_key);
    uint8_t x[16], tag[16];
    aes128_encrypt_block(&k.aes, rfc_msg, x);
    for (unsigned i = 0u; i < 16u; i++) {
        x[i] ^= (uint8_t)(rfc_msg[16u + i] ^ k.k1[i]);
    }
    aes128_encrypt_block(&k.aes, x, x);
    cmac_compute(&k, rfc_msg, 32u, tag);
    assert_memory_equal(tag, x, 16);
}

static void test_key_wipe_zeroes_the_whole_struct(void **state)
{
    (void)state;
    cmac_key_t k;
    cmac_key_init(&k, rfc_key);
    static const cmac_key_t zero;
    assert_memory_not_equal(&k, &zero, sizeof k);
    cmac_key_wipe(&k);
    assert_memory_equal(&k, &zero, sizeof k);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fips197_c1_aes128_encrypts_the_example_block),
        cmocka_unit_test(test_fips197_a1_key_expansion_words_w0_to_w43),
        cmocka_unit_test(test_rfc4493_subkeys_l_k1_k2),
        cmocka_unit_test(test_rfc4493_examples_len_0_16_40_64),
        cmocka_unit_test(test_verify_accepts_every_truncation_1_to_16_whatever_follows),
        cmocka_unit_test(test_verify_rejects_every_single_bit_flip_of_the_tag_at_every_length),
        cmocka_unit_test(test_verify_rejects_every_single_bit_flip_of_the_message),
        cmocka_unit_test(test_verify_refuses_tag_len_0_and_17_and_a_null_tag),
        cmocka_unit_test(test_encrypt_in_place_equals_separate_buffers),
        cmocka_unit_test(test_two_block_message_is_cbc_of_first_block_then_last_xor_k1),
        cmocka_unit_test(test_key_wipe_zeroes_the_whole_struct),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
