/* SPDX-License-Identifier: MIT */
/* test_port_keyblock.c - the key block parser (firmware/port/stm32f4/src/
 * keyblock.c): the block tools/provision_key.py writes (the same bytes are
 * pinned in tests/python/port/test_port_provision.py), erased, foreign and
 * damaged blocks, the CRC-32 against its check value, the wipe. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <stdint.h>
#include <string.h>

#include "keyblock.h"

/* magic "SWK1", key 00 01 .. 0f, CRC-32 0xba4d4b0a (little-endian) */
static const uint8_t reference_block[KEYBLOCK_BYTES] = {
    0x53, 0x57, 0x4b, 0x31, 0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07,
    0x08, 0x09, 0x0a, 0x0b, 0x0c, 0x0d, 0x0e, 0x0f, 0x0a, 0x4b, 0x4d, 0xba,
};

static void test_the_provisioning_tools_block_gives_its_key(void **state)
{
    (void)state;
    uint8_t key[KEYBLOCK_KEY_BYTES];
    assert_int_equal(keyblock_parse(reference_block, key), KEYBLOCK_VALID);
    for (unsigned i = 0u; i < KEYBLOCK_KEY_BYTES; i++) {
        assert_int_equal(key[i], i);
    }
}

static void test_crc32_is_the_ieee_one(void **state)
{
    (void)state;
    assert_int_equal(keyblock_crc32((const uint8_t *)"123456789", 9u), 0xCBF43926u); /* the standard check value */
    assert_int_equal(keyblock_crc32(reference_block, 20u), 0xBA4D4B0Au);
    assert_int_equal(keyblock_crc32(NULL, 0u), 0u);
}

static void test_erased_foreign_and_damaged_blocks_give_no_key(void **state)
{
    (void)state;
    uint8_t key[KEYBLOCK_KEY_BYTES];
    memset(key, 0x5A, sizeof key);
    uint8_t block[KEYBLOCK_BYTES];
    memset(block, 0xFF, sizeof block);
    assert_int_equal(keyblock_parse(block, key), KEYBLOCK_ERASED);
    memset(block, 0x00, sizeof block);
    assert_int_equal(keyblock_parse(block, key), KEYBLOCK_BAD_MAGIC);
    /* every single bit flip is caught, by the magic or the CRC */
    for (unsigned bit = 0u; bit < 8u * KEYBLOCK_BYTES; bit++) {
        memcpy(block, reference_block, sizeof block);
        block[bit / 8u] ^= (uint8_t)(1u << (bit % 8u));
        const keyblock_status_t s = keyblock_parse(block, key);
        assert_int_equal(s, bit < 32u ? KEYBLOCK_BAD_MAGIC : KEYBLOCK_BAD_CRC);
    }
    /* a block cut off after the key (CRC still erased) */
    memcpy(block, reference_block, sizeof block);
    memset(&block[20], 0xFF, 4u);
    assert_int_equal(keyblock_parse(block, key), KEYBLOCK_BAD_CRC);
    for (unsigned i = 0u; i < KEYBLOCK_KEY_BYTES; i++) {
        assert_int_equal(key[i], 0x5A); /* untouched */
    }
    assert_string_equal(keyblock_status_text(KEYBLOCK_ERASED), "erased (never provisioned)");
}

static void test_wipe_zeroes_the_copy(void **state)
{
    (void)state;
    uint8_t key[KEYBLOCK_KEY_BYTES];
    assert_int_equal(keyblock_parse(reference_block, key), KEYBLOCK_VALID);
    keyblock_wipe(key, sizeof key);
    for (unsigned i = 0u; i < KEYBLOCK_KEY_BYTES; i++) {
        assert_int_equal(key[i], 0u);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_provisioning_tools_block_gives_its_key),
        cmocka_unit_test(test_crc32_is_the_ieee_one),
        cmocka_unit_test(test_erased_foreign_and_damaged_blocks_give_no_key),
        cmocka_unit_test(test_wipe_zeroes_the_copy),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
