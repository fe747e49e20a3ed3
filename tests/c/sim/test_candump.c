/* SPDX-License-Identifier: MIT */
/*
 * test_candump.c - candump -l log lines of the SIL (sim/sil/candump.c): what
 * is accepted, every kind of malformed or unsupported line with its reason,
 * the time-order check with file:line, and format/parse round trips.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <string.h>

#include "candump.h"

#ifndef SWIPENAV_TMP
#define SWIPENAV_TMP "/tmp"
#endif

static void test_parses_a_standard_data_frame(void **state)
{
    candump_record_t r;
    char err[200];
    (void)state;
    assert_int_equal(candump_parse_line("(1700000000.123456) can0 0A1#0102\n", &r, err, sizeof err), 1);
    assert_true(r.t_ns == (int64_t)1700000000 * 1000000000 + 123456000);
    assert_string_equal(r.ifname, "can0");
    assert_int_equal(r.frame.id, 0x0A1);
    assert_int_equal(r.frame.dlc, 2);
    assert_int_equal(r.frame.data[0], 0x01);
    assert_int_equal(r.frame.data[1], 0x02);

    assert_int_equal(candump_parse_line("(0.000000) vcan0 7FF#\r\n", &r, err, sizeof err), 1);
    assert_int_equal(r.frame.id, 0x7FF);
    assert_int_equal(r.frame.dlc, 0);
    assert_true(r.t_ns == 0);

    assert_int_equal(candump_parse_line("(1.5) can1 123#deadBEEF00112233", &r, err, sizeof err), 1);
    assert_true(r.t_ns == 1500000000);
    assert_int_equal(r.frame.dlc, 8);
    assert_int_equal(r.frame.data[0], 0xDE);
    assert_int_equal(r.frame.data[3], 0xEF);
    assert_int_equal(r.frame.data[7], 0x33);

    assert_int_equal(candump_parse_line("(2.000000001) can0 001#FF", &r, err, sizeof err), 1);
    assert_true(r.t_ns == 2000000001);
    assert_int_equal(candump_parse_line("(9223372035.999999999) can0 001#", &r, err, sizeof err), 1);
    assert_true(r.t_ns == INT64_C(9223372035999999999));
}

static void test_blank_lines_are_skipped(void **state)
{
    candump_record_t r;
    char err[200];
    (void)state;
    assert_int_equal(candump_parse_line("\n", &r, err, sizeof err), 0);
    assert_int_equal(candump_parse_line("   \r\n", &r, err, sizeof err), 0);
    assert_int_equal(candump_parse_line("", &r, err, sizeof err), 0);
    assert_int_equal(candump_parse_line("\t\r", &r, err, sizeof err), 0);
}

static void expect_reject(const char *line, const char *reason)
{
    candump_record_t r;
    char err[200] = "";
    int rc = candump_parse_line(line, &r, err, sizeof err);
    if (rc != -1 || strstr(err, reason) == NULL) {
        print_error("line '%s': rc %d, err '%s', expected reason containing '%s'\n", line, rc, err, reason);
        fail();
    }
}

static void test_rejects_malformed_and_unsupported_frames(void **state)
{
    (void)state;
    expect_reject("1.000 can0 123#00", "expected '('");
    expect_reject("\r(1.0) can0 123#00", "expected '('"); /* not blank (found by tests/fuzz) */
    expect_reject("  \rx\n", "expected '('");
    expect_reject("(1) can0 123#00", "timestamp must be");
    expect_reject("(1.) can0 123#00", "timestamp must be");
    expect_reject("(1.0000000001) can0 123#00", "more than 9 fraction digits");
    /* seconds * 1e9 must fit int64_t (an overflow, found by tests/fuzz) */
    expect_reject("(9223372036.0) can0 123#00", "timestamp seconds above 9223372035");
    expect_reject("(999999999999.999999) can0 123#00", "timestamp seconds above 9223372035");
    expect_reject("(1.0 can0 123#00", "timestamp must be");
    expect_reject("(1.0)can0 123#00", "expected a space");
    expect_reject("(1.0) can0", "expected a frame");
    expect_reject("(1.0) can0 12#00", "3 hex digits");
    expect_reject("(1.0) can0 1234#00", "3 hex digits");
    expect_reject("(1.0) can0 G23#00", "hexadecimal ID");
    expect_reject("(1.0) can0 800#00", "exceeds 7FF");
    expect_reject("(1.0) can0 12345678#00", "extended (29-bit) and error frames are not supported");
    expect_reject("(1.0) can0 20000080#0000000000000000", "not supported");
    expect_reject("(1.0) can0 123#R", "remote frames (ID#R) are not supported");
    expect_reject("(1.0) can0 123##1112233", "CAN FD frames");
    expect_reject("(1.0) can0 123#012", "even number of hex digits");
    expect_reject("(1.0) can0 123#001122334455667788", "more than 8 data bytes");
    expect_reject("(1.0) can0 123#00.11", "not candump -l format");
    expect_reject("(1.0) can0 123#0011 T", "unexpected text");
    expect_reject("(1.0) can0 123#0X", "even number of hex digits");
}

static void test_format_matches_candump_and_round_trips(void **state)
{
    char buf[CANDUMP_LINE_MAX];
    candump_record_t r;
    can_frame_t f;
    char err[200];
    size_t n;
    unsigned k;
    (void)state;
    memset(&f, 0, sizeof f);
    f.id = 0x0A1;
    f.dlc = 3;
    f.data[0] = 0x01;
    f.data[1] = 0xAB;
    f.data[2] = 0xF0;
    n = candump_format(buf, sizeof buf, 1234567891, "can0", &f);
    assert_string_equal(buf, "(0000000001.234567) can0 0A1#01ABF0\n");
    assert_int_equal(n, strlen(buf));
    n = candump_format(buf, sizeof buf, (int64_t)1700000000 * 1000000000 + 5000, "vcan0", &f);
    assert_string_equal(buf, "(1700000000.000005) vcan0 0A1#01ABF0\n");
    f.dlc = 0;
    f.id = 0x7FF;
    (void)candump_format(buf, sizeof buf, 0, "can0", &f);
    assert_string_equal(buf, "(0000000000.000000) can0 7FF#\n");
    assert_int_equal(candump_format(buf, 10, 0, "can0", &f), 0); /* too small */

    for (k = 0; k < 300; ++k) {
        can_frame_t g;
        unsigned i;
        memset(&g, 0, sizeof g);
        g.id = (uint16_t)((k * 157u) & 0x7FFu);
        g.dlc = (uint8_t)(k % 9u);
        for (i = 0; i < g.dlc; ++i) g.data[i] = (uint8_t)(k * 31u + i * 7u);
        n = candump_format(buf, sizeof buf, (int64_t)k * 1000001000, "can0", &g);
        assert_true(n > 0);
        assert_int_equal(candump_parse_line(buf, &r, err, sizeof err), 1);
        assert_int_equal(r.frame.id, g.id);
        assert_int_equal(r.frame.dlc, g.dlc);
        assert_memory_equal(r.frame.data, g.data, g.dlc);
        assert_true(r.t_ns == (int64_t)k * 1000001000);
    }
}

static const char *write_tmp(const char *name, const char *text)
{
    static char path[512];
    FILE *f;
    snprintf(path, sizeof path, "%s/%s", SWIPENAV_TMP, name);
    f = fopen(path, "w");
    if (f == NULL) {
        print_error("cannot write %s\n", path);
        fail();
    }
    fputs(text, f);
    fclose(f);
    return path;
}

static void test_reader_reports_file_and_line(void **state)
{
    candump_reader_t rd;
    candump_record_t r;
    char err[400];
    char want[600];
    const char *path;
    (void)state;
    path = write_tmp("order.log", "(0.001000) can0 0A1#01\n\n(0.002000) can0 0A2#\n(0.001500) can0 0A3#\n");
    assert_int_equal(candump_reader_open(&rd, path, err, sizeof err), 0);
    assert_int_equal(candump_reader_next(&rd, &r, err, sizeof err), 1);
    assert_int_equal(r.frame.id, 0x0A1);
    assert_int_equal(candump_reader_next(&rd, &r, err, sizeof err), 1);
    assert_int_equal(r.frame.id, 0x0A2);
    assert_int_equal(candump_reader_next(&rd, &r, err, sizeof err), -1);
    snprintf(want, sizeof want, "%s:4: timestamp earlier than the line before", path);
    assert_non_null(strstr(err, want));
    candump_reader_close(&rd);

    path = write_tmp("bad.log", "(0.001000) can0 0A1#01\n(0.002000) can0 0A1#0\n");
    assert_int_equal(candump_reader_open(&rd, path, err, sizeof err), 0);
    assert_int_equal(candump_reader_next(&rd, &r, err, sizeof err), 1);
    assert_int_equal(candump_reader_next(&rd, &r, err, sizeof err), -1);
    snprintf(want, sizeof want, "%s:2: data must be an even number", path);
    assert_non_null(strstr(err, want));
    candump_reader_close(&rd);

    path = write_tmp("ok.log", "(0.001000) can0 0A1#01\n(0.001000) can0 0A1#02");
    assert_int_equal(candump_reader_open(&rd, path, err, sizeof err), 0);
    assert_int_equal(candump_reader_next(&rd, &r, err, sizeof err), 1);
    assert_int_equal(candump_reader_next(&rd, &r, err, sizeof err), 1); /* equal times are in order */
    assert_int_equal(r.frame.data[0], 0x02);
    assert_int_equal(candump_reader_next(&rd, &r, err, sizeof err), 0);
    candump_reader_close(&rd);

    assert_int_equal(candump_reader_open(&rd, SWIPENAV_TMP "/absent.log", err, sizeof err), -1);
    assert_non_null(strstr(err, "absent.log: cannot open"));
}

static const char *write_tmp_bytes(const char *name, const char *bytes, size_t n)
{
    static char path[512];
    FILE *f;
    snprintf(path, sizeof path, "%s/%s", SWIPENAV_TMP, name);
    f = fopen(path, "wb");
    if (f == NULL) {
        print_error("cannot write %s\n", path);
        fail();
    }
    assert_int_equal(fwrite(bytes, 1, n, f), n);
    fclose(f);
    return path;
}

/* A NUL byte anywhere in a line is refused with FILE:LINE and its column:
 * a line starting with one once read as blank and was skipped in silence. */
static void test_reader_refuses_nul_bytes(void **state)
{
    static const char leading[] = "(0.001000) can0 0A1#01\n\0(0.002000) can0 0A2#\n";
    static const char inner[] = "(0.001000) can0 0A1#01\0junk\n";
    static const char alone[] = "\0\n(0.001000) can0 0A1#01\n";
    candump_reader_t rd;
    candump_record_t r;
    char err[400];
    char want[600];
    const char *path;
    (void)state;

    path = write_tmp_bytes("nul_leading.log", leading, sizeof leading - 1);
    assert_int_equal(candump_reader_open(&rd, path, err, sizeof err), 0);
    assert_int_equal(candump_reader_next(&rd, &r, err, sizeof err), 1);
    assert_int_equal(candump_reader_next(&rd, &r, err, sizeof err), -1);
    snprintf(want, sizeof want, "%s:2: NUL byte at column 1", path);
    assert_non_null(strstr(err, want));
    candump_reader_close(&rd);

    path = write_tmp_bytes("nul_inner.log", inner, sizeof inner - 1);
    assert_int_equal(candump_reader_open(&rd, path, err, sizeof err), 0);
    assert_int_equal(candump_reader_next(&rd, &r, err, sizeof err), -1);
    snprintf(want, sizeof want, "%s:1: NUL byte at column 23", path);
    assert_non_null(strstr(err, want));
    candump_reader_close(&rd);

    path = write_tmp_bytes("nul_alone.log", alone, sizeof alone - 1);
    assert_int_equal(candump_reader_open(&rd, path, err, sizeof err), 0);
    assert_int_equal(candump_reader_next(&rd, &r, err, sizeof err), -1);
    snprintf(want, sizeof want, "%s:1: NUL byte at column 1", path);
    assert_non_null(strstr(err, want));
    candump_reader_close(&rd);
}

/* The length limit still holds with the byte-wise reader: CANDUMP_LINE_MAX
 * characters before the newline are read, one more is refused. */
static void test_reader_line_length_limit(void **state)
{
    char text[CANDUMP_LINE_MAX + 8];
    candump_reader_t rd;
    candump_record_t r;
    char err[400];
    const char *head = "(0.001000) can0 0A1#01";
    size_t n = strlen(head);
    const char *path;
    (void)state;
    memcpy(text, head, n);
    memset(text + n, ' ', CANDUMP_LINE_MAX - n); /* trailing blanks are allowed */
    text[CANDUMP_LINE_MAX] = '\n';
    path = write_tmp_bytes("max.log", text, CANDUMP_LINE_MAX + 1);
    assert_int_equal(candump_reader_open(&rd, path, err, sizeof err), 0);
    assert_int_equal(candump_reader_next(&rd, &r, err, sizeof err), 1);
    assert_int_equal(candump_reader_next(&rd, &r, err, sizeof err), 0);
    candump_reader_close(&rd);

    text[CANDUMP_LINE_MAX] = ' ';
    text[CANDUMP_LINE_MAX + 1] = '\n';
    path = write_tmp_bytes("over.log", text, CANDUMP_LINE_MAX + 2);
    assert_int_equal(candump_reader_open(&rd, path, err, sizeof err), 0);
    assert_int_equal(candump_reader_next(&rd, &r, err, sizeof err), -1);
    assert_non_null(strstr(err, ":1: line longer than 256 characters"));
    candump_reader_close(&rd);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_parses_a_standard_data_frame),
        cmocka_unit_test(test_blank_lines_are_skipped),
        cmocka_unit_test(test_rejects_malformed_and_unsupported_frames),
        cmocka_unit_test(test_format_matches_candump_and_round_trips),
        cmocka_unit_test(test_reader_reports_file_and_line),
        cmocka_unit_test(test_reader_refuses_nul_bytes),
        cmocka_unit_test(test_reader_line_length_limit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
