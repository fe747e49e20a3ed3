/* SPDX-License-Identifier: MIT */
/*
 * aes_cmac.h - AES-128 (FIPS 197) and AES-CMAC (RFC 4493) for the command
 * authentication of docs/security.md.
 *
 * Constant time: no branch and no table index depends on the key or on the
 * data (the S-box is computed, not looked up), so the time and the memory
 * accesses of a verification leak nothing about the key or the expected tag.
 * C99, integer only, no heap; the expanded key lives in the caller's struct.
 * Bitsliced (aes_cmac.c): on the Cortex-M4 one block is about 3,900
 * instructions, cmac_verify of a one-block message about 4,200 (make
 * port-bench). Checked by tests/c/test_aes_cmac.c (FIPS 197, RFC 4493),
 * tests/python/firmware/test_firmware_cmac_*.py (the cryptography package,
 * valgrind memcheck) and tests/fuzz/fuzz_cmac_verify.c.
 */
#ifndef SWIPENAV_AES_CMAC_H
#define SWIPENAV_AES_CMAC_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define AES128_KEY_BYTES 16u
#define AES_BLOCK_BYTES 16u

/* AES-128 expanded key: the 11 round keys in the bitsliced form that
 * aes_cmac.c computes with (round key i, plane b: bit b of each of its 16
 * bytes, byte 4c + r at bit 4r + c); 176 bytes, as the 44 words of FIPS 197
 * would be. aes128_key_word() reads w[i] back. */
typedef struct {
    uint16_t rk[11][8];
} aes128_key_t;

/* CMAC key: the expanded AES key and the subkeys K1, K2 of RFC 4493 2.3. */
typedef struct {
    aes128_key_t aes;
    uint8_t k1[AES_BLOCK_BYTES];
    uint8_t k2[AES_BLOCK_BYTES];
} cmac_key_t;

/* FIPS 197 5.2 key expansion. */
void aes128_expand_key(aes128_key_t *out, const uint8_t key[AES128_KEY_BYTES]);

/* w[i] of FIPS 197 5.2 (big-endian, as FIPS 197 writes it), 0 <= i < 44,
 * read back from the expanded key (0 for i >= 44); for tests. */
uint32_t aes128_key_word(const aes128_key_t *key, unsigned i);

/* FIPS 197 5.1: in and out may be the same buffer. */
void aes128_encrypt_block(const aes128_key_t *key, const uint8_t in[AES_BLOCK_BYTES],
                          uint8_t out[AES_BLOCK_BYTES]);

/* Expand key and derive K1, K2 (RFC 4493 2.3). */
void cmac_key_init(cmac_key_t *out, const uint8_t key[AES128_KEY_BYTES]);

/* The full 16-byte tag T of RFC 4493 2.4 over msg[0..len-1] (len may be 0;
 * msg may be NULL when len is 0). */
void cmac_compute(const cmac_key_t *key, const uint8_t *msg, size_t len,
                  uint8_t tag[AES_BLOCK_BYTES]);

/* true when the first tag_len bytes of the tag over msg equal tag[0..tag_len-1]
 * (1 <= tag_len <= 16: the truncation of RFC 4493 / SecOC takes the first,
 * most significant bytes). The comparison takes the same time whichever
 * byte differs. tag_len outside 1..16 returns false. */
bool cmac_verify(const cmac_key_t *key, const uint8_t *msg, size_t len,
                 const uint8_t *tag, size_t tag_len);

/* Overwrite a key struct with zeros in a way the compiler cannot drop. */
void cmac_key_wipe(cmac_key_t *key);

#endif
