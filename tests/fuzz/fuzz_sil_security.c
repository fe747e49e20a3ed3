/* SPDX-License-Identifier: MIT */
/*
 * fuzz_sil_security.c - libFuzzer harness of the SIL's key file and
 * freshness file parsers (sim/sil/sil_security.c), as --key and
 * --freshness-file read them. The input is the file's contents; byte 0
 * selects the parser (even: key, odd: freshness), the rest is the file.
 *
 * Invariants (a violation aborts):
 *  - refused: one line (no newline), naming the file;
 *  - a key accepted: exactly 32 hex digits, optionally one newline, and the
 *    16 bytes are those digits; nothing read past the file's end (ASan);
 *  - a freshness value accepted: 1..10 decimal digits, optionally one
 *    newline, value <= 2^32 - 1 equal to the digits; refused otherwise.
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sil_security.h"

#define CHECK(cond)                                                                  \
    do {                                                                             \
        if (!(cond)) {                                                               \
            fprintf(stderr, "fuzz_sil_security: invariant violated: %s\n", #cond);   \
            abort();                                                                 \
        }                                                                            \
    } while (0)

static int hexval(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char err[512];
    char *buf;
    size_t n, body, i;
    if (size == 0) {
        return 0;
    }
    n = size - 1;
    /* an exact-size heap copy: ASan sees any read past the file's end */
    buf = (char *)malloc(n > 0 ? n : 1);
    if (buf == NULL) {
        return 0;
    }
    memcpy(buf, data + 1, n);
    err[0] = '\0';
    body = (n > 0 && buf[n - 1] == '\n') ? n - 1 : n;
    if ((data[0] & 1u) == 0u) {
        uint8_t key[16];
        bool want = body == 32;
        for (i = 0; want && i < 32; i++) {
            want = hexval(buf[i]) >= 0;
        }
        memset(key, 0xAA, sizeof key);
        const int rc = sil_key_parse(buf, n, "fuzz.key", key, err, sizeof err);
        CHECK((rc == 0) == want);
        if (rc == 0) {
            for (i = 0; i < 16; i++) {
                CHECK(key[i] == (uint8_t)(hexval(buf[2 * i]) * 16 + hexval(buf[2 * i + 1])));
            }
        } else {
            CHECK(strchr(err, '\n') == NULL && strstr(err, "fuzz.key") != NULL);
        }
    } else {
        uint32_t v = 7u;
        unsigned long long want_v = 0;
        bool want = body >= 1 && body <= 10;
        for (i = 0; want && i < body; i++) {
            want = buf[i] >= '0' && buf[i] <= '9';
            want_v = want_v * 10u + (unsigned)(buf[i] - '0');
        }
        want = want && want_v <= 4294967295ull;
        const int rc = sil_freshness_parse(buf, n, "fuzz.fresh", &v, err, sizeof err);
        CHECK((rc == 0) == want);
        if (rc == 0) {
            CHECK(v == (uint32_t)want_v);
        } else {
            CHECK(v == 7u); /* a refused file sets nothing */
            CHECK(strchr(err, '\n') == NULL && strstr(err, "fuzz.fresh") != NULL);
        }
    }
    free(buf);
    return 0;
}
