/* SPDX-License-Identifier: MIT */
/*
 * ref_cli.c - drives firmware/core/src/aes_cmac.c for
 * test_firmware_cmac_reference.py, one case per stdin line:
 *   KEY BLOCK MSG REFTAG N BIT      (hex; MSG "-" when empty)
 * answers one line:
 *   TAG AES(KEY, BLOCK) verify(REFTAG, N) verify(REFTAG with BIT flipped, N)
 * Exit 2 on a malformed line.
 */
#include <stdio.h>
#include <string.h>

#include "aes_cmac.h"

static int unhex(const char *s, uint8_t *out, size_t cap, size_t *len)
{
    size_t n = strlen(s);
    if (strcmp(s, "-") == 0) {
        *len = 0u;
        return 0;
    }
    if (n % 2u != 0u || n / 2u > cap) {
        return -1;
    }
    for (size_t i = 0u; i < n / 2u; i++) {
        unsigned v;
        if (sscanf(&s[2u * i], "%2x", &v) != 1) {
            return -1;
        }
        out[i] = (uint8_t)v;
    }
    *len = n / 2u;
    return 0;
}

static void put_hex(const uint8_t *p, size_t n)
{
    for (size_t i = 0u; i < n; i++) {
        printf("%02x", p[i]);
    }
}

int main(void)
{
    char k_s[64], b_s[64], m_s[300], t_s[64];
    unsigned n, bit;
    while (scanf("%63s %63s %299s %63s %u %u", k_s, b_s, m_s, t_s, &n, &bit) == 6) {
        uint8_t key[16], block[16], msg[128], ref[16], tag[16], enc[16];
        size_t kl, bl, ml, tl;
        if (unhex(k_s, key, 16u, &kl) != 0 || kl != 16u || unhex(b_s, block, 16u, &bl) != 0 || bl != 16u ||
            unhex(m_s, msg, sizeof msg, &ml) != 0 || unhex(t_s, ref, 16u, &tl) != 0 || tl != 16u ||
            bit >= 8u * n || n > 16u) {
            fprintf(stderr, "ref_cli: bad line\n");
            return 2;
        }
        cmac_key_t ck;
        cmac_key_init(&ck, key);
        cmac_compute(&ck, ml > 0u ? msg : NULL, ml, tag);
        aes128_encrypt_block(&ck.aes, block, enc);
        const int ok = cmac_verify(&ck, msg, ml, ref, n);
        ref[bit / 8u] ^= (uint8_t)(1u << (bit % 8u));
        const int flipped = cmac_verify(&ck, msg, ml, ref, n);
        put_hex(tag, 16u);
        putchar(' ');
        put_hex(enc, 16u);
        printf(" %d %d\n", ok, flipped);
        cmac_key_wipe(&ck);
    }
    return 0;
}
