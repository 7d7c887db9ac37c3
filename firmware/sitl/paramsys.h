/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The CRTP param subsystem (port 2) as crazyflie-firmware's param_logic.c serves cflib 0.1.34
 * with protocol version >= 11 (docs/crtp_cflib.md §3, §4, §7): TOC v2 (channel 0), read (1: reply
 * [id u16, status 0, value] or [id u16, ENOENT]), write (2: the request echoed; read-only params
 * get no reply, unknown ids [id u16, ENOENT]), misc (3): set-by-name, extended type (v1/v2),
 * default value (v1/v2), persistent store/get-state/clear (this SITL has no persistent storage:
 * ENOENT for every id), and VALUE_UPDATED sent to the client.
 *
 * A row may carry a check: a write of a value it refuses keeps the old value, which is sent back
 * as VALUE_UPDATED right after the echo (so cflib's cache shows what the drone really uses), and
 * counts in `refused`. Every accepted write calls the changed hook with the param id.
 */
#ifndef SITL_PARAMSYS_H
#define SITL_PARAMSYS_H

#include <stdint.h>

#include "crtp.h"
#include "registry.h"

#define SITL_PARAM_MAX 64u

typedef void (*sitl_param_changed_fn)(void *ctx, uint16_t id);

typedef struct {
  const sitl_param_var_t *vars;
  uint16_t nvars;
  void *base;
  uint32_t crc;
  uint8_t defaults[SITL_PARAM_MAX][4];  /* values at init */
  sitl_param_changed_fn changed;
  void *changed_ctx;
  uint32_t refused;
} sitl_param_t;

/* Captures the current values as defaults. 0 on success; -1 - i if row i is invalid; -1000 if
 * there are more than SITL_PARAM_MAX rows. */
int sitl_param_init(sitl_param_t *p, const sitl_param_var_t *vars, uint16_t nvars, void *base,
                    sitl_param_changed_fn changed, void *changed_ctx);
void sitl_param_handle(sitl_param_t *p, const crtp_packet_t *rx, const crtp_sink_t *out);

#endif
