/* SPDX-License-Identifier: MIT */
/*
 * plant_file.h - plant parameters from a flat key = number file
 * (sim/params/plant.toml) and from `plant.<key>` overrides of a scenario file.
 */
#ifndef SWIPENAV_SIM_PLANT_FILE_H
#define SWIPENAV_SIM_PLANT_FILE_H

#include <stdbool.h>
#include <stddef.h>

#include "conf.h"
#include "plant.h"

/* Applies every entry of conf whose key starts with prefix ("" = every
 * entry; "plant." for scenario overrides; entries without the prefix are left
 * to the caller). require_all: every plant key must be present. Then checks
 * the result with plant_params_check(). 0, or -1 with err = "FILE:LINE: reason". */
int plant_file_apply(const conf_t *conf, const char *prefix, bool require_all,
                     plant_params_t *params, char *err, size_t err_len);

/* Parses path and applies it with require_all (the plant file). conf is the
 * caller's scratch (no heap, too big for a small stack). */
int plant_file_load(conf_t *scratch, const char *path, plant_params_t *params, char *err,
                    size_t err_len);

#endif
