/* SPDX-License-Identifier: MIT */
/* keyblock.c - parse the key block (keyblock.h). */
#include "keyblock.h"

static uint32_t le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

uint32_t keyblock_crc32(const uint8_t *data, uint32_t len)
{
    uint32_t crc = 0xFFFFFFFFu;
    for (uint32_t i = 0u; i < len; i++) {
        crc ^= data[i];
        for (unsigned b = 0u; b < 8u; b++) {
            /* branch-free: the key's bits go through here */
            crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
        }
    }
    return ~crc;
}

keyblock_status_t keyblock_parse(const uint8_t block[KEYBLOCK_BYTES], uint8_t key[KEYBLOCK_KEY_BYTES])
{
    uint8_t all = 0xFFu;
    for (uint32_t i = 0u; i < KEYBLOCK_BYTES; i++) {
        all &= block[i];
    }
    if (all == 0xFFu) {
        return KEYBLOCK_ERASED;
    }
    if (le32(block) != KEYBLOCK_MAGIC) {
        return KEYBLOCK_BAD_MAGIC;
    }
    if (le32(&block[4u + KEYBLOCK_KEY_BYTES]) != keyblock_crc32(block, 4u + KEYBLOCK_KEY_BYTES)) {
        return KEYBLOCK_BAD_CRC;
    }
    for (uint32_t i = 0u; i < KEYBLOCK_KEY_BYTES; i++) {
        key[i] = block[4u + i];
    }
    return KEYBLOCK_VALID;
}

void keyblock_wipe(uint8_t *p, uint32_t n)
{
    volatile uint8_t *v = p;
    for (uint32_t i = 0u; i < n; i++) {
        v[i] = 0u;
    }
}

const char *keyblock_status_text(keyblock_status_t s)
{
    switch (s) {
    case KEYBLOCK_VALID: return "valid";
    case KEYBLOCK_ERASED: return "erased (never provisioned)";
    case KEYBLOCK_BAD_MAGIC: return "no key block magic";
    case KEYBLOCK_BAD_CRC: return "CRC mismatch (damaged)";
    default: return "?";
    }
}
