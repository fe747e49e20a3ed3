/* SPDX-License-Identifier: MIT */
/*
 * test_conf.c - the flat `key = number` reader of the SIL (sim/sil/conf.c):
 * the accepted TOML subset, and a FILE:LINE reason for everything else.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "conf.h"

static conf_t conf;

#ifndef SWIPENAV_TMP
#define SWIPENAV_TMP "/tmp"
#endif

static void test_accepts_the_flat_toml_subset(void **state)
{
    char err[300];
    const conf_entry_t *e;
    (void)state;
    assert_int_equal(conf_parse_text(&conf, "a.conf",
                                     "# header\n"
                                     "\n"
                                     "duration_s = 30   # s, comment\n"
                                     "  start_x_m=-1.25\n"
                                     "plant.mass_kg = 2.5e0#no space before the comment\r\n"
                                     "node_id = 7\n"
                                     "\tneg = -0\n"
                                     "tiny = 1E-3\n"
                                     "plus = +4.0\n"
                                     "dash-key_2 = 0.5",
                                     err, sizeof err),
                     0);
    assert_int_equal(conf.count, 8);
    e = conf_get(&conf, "duration_s");
    assert_non_null(e);
    assert_true(e->value == 30.0 && e->is_integer && e->line == 3);
    e = conf_get(&conf, "start_x_m");
    assert_true(e != NULL && e->value == -1.25 && !e->is_integer && e->line == 4);
    e = conf_get(&conf, "plant.mass_kg");
    assert_true(e != NULL && e->value == 2.5 && !e->is_integer);
    e = conf_get(&conf, "node_id");
    assert_true(e != NULL && e->value == 7.0 && e->is_integer);
    e = conf_get(&conf, "tiny");
    assert_true(e != NULL && fabs(e->value - 1e-3) < 1e-18 && !e->is_integer);
    e = conf_get(&conf, "plus");
    assert_true(e != NULL && e->value == 4.0);
    assert_non_null(conf_get(&conf, "dash-key_2"));
    assert_null(conf_get(&conf, "absent"));
}

static void expect_error(const char *text, const char *want)
{
    char err[300] = "";
    int rc = conf_parse_text(&conf, "s.conf", text, err, sizeof err);
    if (rc != -1 || strstr(err, want) == NULL) {
        print_error("text '%s': rc %d, err '%s', want '%s'\n", text, rc, err, want);
        fail();
    }
}

static void test_rejects_everything_else_with_file_and_line(void **state)
{
    (void)state;
    expect_error("a = 1\n[table]\n", "s.conf:2: tables ([...]) are not supported");
    expect_error("a = \"text\"\n", "s.conf:1: value must be a decimal number");
    expect_error("a = true\n", "s.conf:1: value must be a decimal number");
    expect_error("a = 0x10\n", "s.conf:1: value must be a decimal number");
    expect_error("a = 1_000\n", "s.conf:1: value must be a decimal number");
    expect_error("a = inf\n", "s.conf:1: value must be a decimal number");
    expect_error("a = nan\n", "s.conf:1: value must be a decimal number");
    expect_error("a = .5\n", "s.conf:1: value must be a decimal number");
    expect_error("a = 5.\n", "s.conf:1: value must be a decimal number");
    expect_error("a = 05\n", "s.conf:1: value must be a decimal number");
    expect_error("a = 1e\n", "s.conf:1: value must be a decimal number");
    expect_error("a = [1, 2]\n", "s.conf:1: value must be a decimal number");
    expect_error("a = 1 2\n", "s.conf:1: unexpected text after the value");
    expect_error("\n\na 1\n", "s.conf:3: expected '=' after key");
    expect_error("a =\n", "s.conf:1: value must be a decimal number");
    expect_error("\"a\" = 1\n", "s.conf:1: expected `key = number`");
    expect_error("a..b = 1\n", "s.conf:1: expected `key = number`");
    expect_error("a. = 1\n", "s.conf:1: expected `key = number`");
    expect_error("a = 1\nb = 2\na = 3\n", "s.conf:3: duplicate key 'a' (first set on line 1)");
    expect_error("a = 1e999\n", "s.conf:1: number 1e999 out of range");
    expect_error("a = 9007199254740993\n", "s.conf:1: integer 9007199254740993 not below 2^53");
}

static void test_missing_file_is_an_error(void **state)
{
    char err[300];
    (void)state;
    assert_int_equal(conf_parse_file(&conf, "/nonexistent/x.conf", err, sizeof err), -1);
    assert_non_null(strstr(err, "/nonexistent/x.conf: cannot open"));
}

static void test_conf_error_prefixes_file_and_line(void **state)
{
    char err[300];
    (void)state;
    assert_int_equal(conf_parse_text(&conf, "k.conf", "\nfoo = 3\n", err, sizeof err), 0);
    conf_error(&conf, conf_get(&conf, "foo"), err, sizeof err, "unknown key '%s'", "foo");
    assert_string_equal(err, "k.conf:2: unknown key 'foo'");
    conf_error(&conf, NULL, err, sizeof err, "missing key '%s'", "bar");
    assert_string_equal(err, "k.conf: missing key 'bar'");
}

static const char *write_tmp_bytes(const char *name, const char *bytes, size_t n)
{
    static char path[512];
    FILE *f;
    snprintf(path, sizeof path, "%s/%s", SWIPENAV_TMP, name);
    f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(bytes, 1, n, f), n);
    fclose(f);
    return path;
}

/* A NUL byte in a file line is refused with FILE:LINE and its column (a
 * line starting with one once read as blank, and the rest of it was lost). */
static void test_file_with_a_nul_byte_is_refused(void **state)
{
    static const char leading[] = "a = 1\n\0b = 2\n";
    static const char inner[] = "a = 1\0 b = 2\n";
    char err[600], want[700];
    const char *path;
    (void)state;
    path = write_tmp_bytes("nul_leading.conf", leading, sizeof leading - 1);
    assert_int_equal(conf_parse_file(&conf, path, err, sizeof err), -1);
    snprintf(want, sizeof want, "%s:2: NUL byte at column 1", path);
    assert_string_equal(strstr(err, want) != NULL ? want : err, want);
    path = write_tmp_bytes("nul_inner.conf", inner, sizeof inner - 1);
    assert_int_equal(conf_parse_file(&conf, path, err, sizeof err), -1);
    snprintf(want, sizeof want, "%s:1: NUL byte at column 6", path);
    assert_string_equal(strstr(err, want) != NULL ? want : err, want);
}

/* The file reader and the text reader keep the same line-length limit. */
static void test_file_and_text_agree_on_the_line_limit(void **state)
{
    char text[CONF_LINE_MAX + 8];
    char err[600];
    const char *path;
    size_t n;
    (void)state;
    memcpy(text, "a = 1", 5);
    memset(text + 5, ' ', CONF_LINE_MAX + 1 - 5); /* 511 characters: 510 and a '\r' */
    n = CONF_LINE_MAX + 1;
    text[n] = '\n';
    text[n + 1] = '\0';
    path = write_tmp_bytes("max.conf", text, n + 1);
    assert_int_equal(conf_parse_file(&conf, path, err, sizeof err), 0);
    assert_int_equal(conf_parse_text(&conf, "max.conf", text, err, sizeof err), 0);
    text[n] = ' ';
    text[n + 1] = '\n';
    text[n + 2] = '\0';
    path = write_tmp_bytes("over.conf", text, n + 2);
    assert_int_equal(conf_parse_file(&conf, path, err, sizeof err), -1);
    assert_non_null(strstr(err, ":1: line longer than 510 characters"));
    assert_int_equal(conf_parse_text(&conf, "over.conf", text, err, sizeof err), -1);
    assert_non_null(strstr(err, ":1: line longer than 510 characters"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_accepts_the_flat_toml_subset),
        cmocka_unit_test(test_rejects_everything_else_with_file_and_line),
        cmocka_unit_test(test_missing_file_is_an_error),
        cmocka_unit_test(test_conf_error_prefixes_file_and_line),
        cmocka_unit_test(test_file_with_a_nul_byte_is_refused),
        cmocka_unit_test(test_file_and_text_agree_on_the_line_limit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
