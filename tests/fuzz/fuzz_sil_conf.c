/* SPDX-License-Identifier: MIT */
/*
 * fuzz_sil_conf.c - libFuzzer harness of the SIL configuration reader: the
 * flat `key = number` parser (sim/sil/conf.c) and the scenario loader
 * (sil_scenario_load in sim/sil/sil_world.c), as the SIL reads --config.
 * The input is the whole file.
 *
 * Invariants (a violation aborts):
 *  - refused: one line "fuzz.conf:LINE: reason" or "fuzz.conf: reason";
 *  - accepted by the parser: every key a bare dotted key shorter than
 *    CONF_KEY_MAX, no key twice, values finite, integer literals integral
 *    below 2^53, line numbers rising; the text reader (conf_parse_text)
 *    agrees with the stream reader on inputs without a NUL byte;
 *  - accepted by the scenario loader: every field in its documented range,
 *    the time arithmetic of main_lockstep.c (log_t0 in ns, duration in
 *    ticks) representable (UBSan reports an overflow), and sil_world_init()
 *    accepts the scene (a scene the loader accepts must run).
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "conf.h"
#include "fuzz_plant_defaults.h"
#include "sil_world.h"

#define CHECK(cond)                                                              \
    do {                                                                         \
        if (!(cond)) {                                                           \
            fprintf(stderr, "fuzz_sil_conf: invariant violated: %s\n", #cond);   \
            abort();                                                             \
        }                                                                        \
    } while (0)

static conf_t conf, conf_text;
static sil_world_t world;
static char text[65536];

static bool valid_key(const char *k)
{
    size_t i, n = strlen(k);
    bool part = false;
    if (n == 0 || n >= CONF_KEY_MAX) {
        return false;
    }
    for (i = 0; i < n; i++) {
        const char c = k[i];
        if (c == '.') {
            if (!part) {
                return false;
            }
            part = false;
        } else if ((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                   c == '_' || c == '-') {
            part = true;
        } else {
            return false;
        }
    }
    return part;
}

static void check_error(const char *err)
{
    CHECK(strncmp(err, "fuzz.conf:", 10) == 0 || strncmp(err, "fuzz.conf: ", 11) == 0);
    CHECK(strchr(err, '\n') == NULL && strlen(err) > 11);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char err[1024];
    plant_params_t plant;
    sil_scenario_t sc;
    size_t i, j;
    int rc;
    FILE *f;
    if (size == 0 || size >= sizeof text) {
        return 0;
    }
    f = fmemopen((void *)(uintptr_t)data, size, "r");
    CHECK(f != NULL);
    err[0] = '\0';
    rc = conf_parse_stream(&conf, "fuzz.conf", f, err, sizeof err);
    fclose(f);

    /* the text reader sees the same lines when there is no NUL byte */
    if (memchr(data, '\0', size) == NULL) {
        char err2[1024];
        int rc2;
        memcpy(text, data, size);
        text[size] = '\0';
        rc2 = conf_parse_text(&conf_text, "fuzz.conf", text, err2, sizeof err2);
        CHECK(rc2 == rc);
        if (rc != 0) {
            CHECK(strcmp(err, err2) == 0);
        } else {
            CHECK(conf_text.count == conf.count);
            for (i = 0; i < conf.count; i++) {
                CHECK(strcmp(conf.entry[i].key, conf_text.entry[i].key) == 0);
                CHECK(conf.entry[i].value == conf_text.entry[i].value);
                CHECK(conf.entry[i].is_integer == conf_text.entry[i].is_integer);
                CHECK(conf.entry[i].line == conf_text.entry[i].line);
            }
        }
    }
    if (rc != 0) {
        check_error(err);
        return 0;
    }
    CHECK(conf.count <= CONF_MAX_ENTRIES);
    for (i = 0; i < conf.count; i++) {
        const conf_entry_t *e = &conf.entry[i];
        CHECK(valid_key(e->key));
        CHECK(isfinite(e->value));
        if (e->is_integer) {
            CHECK(fabs(e->value) < 9007199254740992.0 && e->value == floor(e->value));
        }
        CHECK(i == 0 || e->line > conf.entry[i - 1].line);
        CHECK(conf_get(&conf, e->key) == e);
        for (j = 0; j < i; j++) {
            CHECK(strcmp(conf.entry[j].key, e->key) != 0);
        }
    }

    fuzz_plant_defaults(&plant);
    err[0] = '\0';
    if (sil_scenario_load(&conf, &plant, &sc, err, sizeof err) != 0) {
        check_error(err);
        return 0;
    }
    CHECK(sc.duration_s > 0.0 && sc.duration_s <= 1e6);
    CHECK(fabs(sc.start_x_m) <= 30000.0 && fabs(sc.start_y_m) <= 30000.0);
    CHECK(isfinite(sc.start_theta_rad));
    CHECK(sc.node_id <= ROBOT_NODE_ID_MAX);
    CHECK(sc.settle_s >= 0.0 && sc.settle_s <= 1e6);
    CHECK(sc.log_t0_us >= 0);
    {
        /* what main_lockstep.c computes from the scene */
        volatile int64_t t0_ns = sc.log_t0_us * 1000;
        volatile uint64_t n_ticks = (uint64_t)floor(sc.duration_s * 1000.0 + 0.5);
        volatile uint64_t settle = (uint64_t)floor(sc.settle_s * 1000.0 + 0.5);
        (void)t0_ns;
        (void)n_ticks;
        (void)settle;
    }
    err[0] = '\0';
    rc = sil_world_init(&world, &plant, sc.start_x_m, sc.start_y_m, sc.start_theta_rad, sc.node_id,
                        err, sizeof err);
    if (rc != 0) {
        fprintf(stderr, "fuzz_sil_conf: accepted scene refused by sil_world_init: %s\n", err);
        abort();
    }
    return 0;
}
