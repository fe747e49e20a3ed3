/* SPDX-License-Identifier: MIT */
/*
 * plant_file.c - see plant_file.h.
 */
#include "plant_file.h"

#include <stdio.h>
#include <string.h>

static void known_keys(char *buf, size_t len)
{
    size_t i, used = 0;
    buf[0] = '\0';
    for (i = 0; i < plant_param_count && used + 1 < len; ++i) {
        int n = snprintf(buf + used, len - used, "%s%s", i ? ", " : "", plant_param_info[i].key);
        if (n < 0) {
            break;
        }
        used += (size_t)n;
    }
}

int plant_file_apply(const conf_t *conf, const char *prefix, bool require_all,
                     plant_params_t *params, char *err, size_t err_len)
{
    const size_t plen = strlen(prefix);
    char why[200];
    char keys[512];
    size_t i;
    for (i = 0; i < conf->count; ++i) {
        const conf_entry_t *e = &conf->entry[i];
        int rc;
        if (strncmp(e->key, prefix, plen) != 0) {
            continue;
        }
        rc = plant_params_set(params, e->key + plen, e->value, e->is_integer, why, sizeof why);
        if (rc == -1) {
            known_keys(keys, sizeof keys);
            conf_error(conf, e, err, err_len, "unknown plant key '%s' (known: %s)", e->key, keys);
            return -1;
        }
        if (rc != 0) {
            conf_error(conf, e, err, err_len, "%s%s", prefix, why);
            return -1;
        }
    }
    if (require_all) {
        for (i = 0; i < plant_param_count; ++i) {
            char full[CONF_KEY_MAX + 16];
            snprintf(full, sizeof full, "%s%s", prefix, plant_param_info[i].key);
            if (conf_get(conf, full) == NULL) {
                conf_error(conf, NULL, err, err_len, "missing key '%s' [%s]", full,
                           plant_param_info[i].unit);
                return -1;
            }
        }
    }
    if (plant_params_check(params, why, sizeof why) != 0) {
        conf_error(conf, NULL, err, err_len, "%s", why);
        return -1;
    }
    return 0;
}

int plant_file_load(conf_t *scratch, const char *path, plant_params_t *params, char *err,
                    size_t err_len)
{
    memset(params, 0, sizeof *params);
    if (conf_parse_file(scratch, path, err, err_len) != 0) {
        return -1;
    }
    return plant_file_apply(scratch, "", true, params, err, err_len);
}
