/* SPDX-License-Identifier: MIT */
/*
 * fuzz_cmac_verify.c - libFuzzer harness of the firmware's AES-CMAC
 * (firmware/core/src/aes_cmac.c): the input is
 *   key (16 bytes) || tag_len (1 byte, any value) || tag (16 bytes) || msg
 * (msg: the rest, at most 256 bytes are used: the commands of
 * docs/security.md are 7..15 bytes; longer ones only repeat the block loop).
 *
 * Invariants (a violation aborts):
 *  - cmac_verify(msg, cmac_compute(msg), n) holds for every n in 1..16;
 *  - cmac_verify of the fuzzed tag and tag_len equals a plain byte compare
 *    of its first tag_len bytes with cmac_compute(msg), and is false for a
 *    tag_len outside 1..16;
 *  - the computed tag with any one bit flipped (the bit chosen by the
 *    input) fails at the length that covers that bit;
 *  - a second cmac_key_init of the same key gives the same tag (no state
 *    kept between calls), and cmac_key_wipe leaves the struct all zero.
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "aes_cmac.h"

#define MSG_MAX 256u

#define CHECK(cond)                                                                 \
    do {                                                                            \
        if (!(cond)) {                                                              \
            fprintf(stderr, "fuzz_cmac_verify: invariant violated: %s\n", #cond); \
            abort();                                                                \
        }                                                                           \
    } while (0)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 33u) {
        return 0;
    }
    const uint8_t *key = data;
    const size_t tag_len = data[16];
    const uint8_t *tag = &data[17];
    size_t len = size - 33u;
    len = len > MSG_MAX ? MSG_MAX : len;
    /* a private copy, so a read past msg[len - 1] is an ASan report; NULL
     * for the empty message, as the API allows */
    uint8_t *msg = len > 0u ? malloc(len) : NULL;
    CHECK(len == 0u || msg != NULL);
    if (len > 0u) {
        memcpy(msg, &data[33], len);
    }

    cmac_key_t ck;
    cmac_key_init(&ck, key);
    uint8_t t[AES_BLOCK_BYTES];
    cmac_compute(&ck, msg, len, t);

    for (size_t n = 1u; n <= AES_BLOCK_BYTES; n++) {
        CHECK(cmac_verify(&ck, msg, len, t, n));
    }
    const bool plain = tag_len >= 1u && tag_len <= AES_BLOCK_BYTES && memcmp(tag, t, tag_len) == 0;
    CHECK(cmac_verify(&ck, msg, len, tag, tag_len) == plain);

    const unsigned bit = (unsigned)(tag_len % (8u * AES_BLOCK_BYTES));
    uint8_t flipped[AES_BLOCK_BYTES];
    memcpy(flipped, t, sizeof flipped);
    flipped[bit / 8u] ^= (uint8_t)(1u << (bit % 8u));
    CHECK(!cmac_verify(&ck, msg, len, flipped, bit / 8u + 1u));
    CHECK(!cmac_verify(&ck, msg, len, flipped, AES_BLOCK_BYTES));

    cmac_key_t again;
    uint8_t t2[AES_BLOCK_BYTES];
    cmac_key_init(&again, key);
    cmac_compute(&again, msg, len, t2);
    CHECK(memcmp(t, t2, sizeof t) == 0);
    cmac_key_wipe(&again);
    static const cmac_key_t zero;
    CHECK(memcmp(&again, &zero, sizeof again) == 0);

    free(msg);
    return 0;
}
