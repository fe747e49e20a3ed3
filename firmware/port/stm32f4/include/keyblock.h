/* SPDX-License-Identifier: MIT */
/*
 * keyblock.h - the per-robot key block in flash (flash_layout.h: sector 11
 * at 0x080E0000), written at flashing time by tools/provision_key.py:
 *
 *   offset  size  field
 *   0       4     magic KEYBLOCK_MAGIC, little-endian ("SWK1")
 *   4       16    the AES-128 key, in the key file's byte order
 *   20      4     CRC-32 (IEEE 802.3, as zlib.crc32) of bytes 0..19, little-endian
 *
 * The CRC catches a torn or partly erased block, not an attacker (anyone who
 * can write this flash can also replace the firmware). Chip-independent:
 * unit-tested natively.
 */
#ifndef SWIPENAV_KEYBLOCK_H
#define SWIPENAV_KEYBLOCK_H

#include <stdint.h>

#define KEYBLOCK_MAGIC 0x314B5753u /* bytes 'S' 'W' 'K' '1' */
#define KEYBLOCK_BYTES 24u
#define KEYBLOCK_KEY_BYTES 16u

typedef enum {
    KEYBLOCK_VALID = 0,
    KEYBLOCK_ERASED = 1,    /* all 0xFF: never provisioned */
    KEYBLOCK_BAD_MAGIC = 2, /* not a key block */
    KEYBLOCK_BAD_CRC = 3    /* a key block, damaged */
} keyblock_status_t;

/* Check block; on KEYBLOCK_VALID copy the key into key (untouched otherwise). */
keyblock_status_t keyblock_parse(const uint8_t block[KEYBLOCK_BYTES], uint8_t key[KEYBLOCK_KEY_BYTES]);

/* CRC-32 (reflected polynomial 0xEDB88320, init and final xor 0xFFFFFFFF). */
uint32_t keyblock_crc32(const uint8_t *data, uint32_t len);

/* Overwrite n bytes with zeros through a volatile pointer (the compiler may
 * not drop it as a dead store). */
void keyblock_wipe(uint8_t *p, uint32_t n);

const char *keyblock_status_text(keyblock_status_t s);

#endif
