/* SPDX-License-Identifier: MIT */
/*
 * version.h - the firmware's version, reported in FirmwareInfo (with the
 * protocol fingerprint of firmware/protocol/swipenav_dbc_hash.h and the
 * port's build id). Semantic versioning: a protocol change that a host of
 * the previous version cannot decode raises the minor version until 1.0.
 */
#ifndef SWIPENAV_VERSION_H
#define SWIPENAV_VERSION_H

#define SWIPENAV_FW_VERSION_MAJOR 0u  /* 0..15 on the bus */
#define SWIPENAV_FW_VERSION_MINOR 3u  /* 0..63 */
#define SWIPENAV_FW_VERSION_PATCH 0u  /* 0..63 */

#endif
