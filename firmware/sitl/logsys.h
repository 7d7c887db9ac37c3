/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The CRTP log subsystem (port 5) as crazyflie-firmware's log.c serves it to cflib 0.1.34
 * (docs/crtp_cflib.md §4, §5): TOC v2 on channel 0, block control on channel 1 (every reply is the
 * 3 bytes [cmd, blockId, errno]), periodic data on channel 2 ([blockId, timestamp u24 ms,
 * values...], at most 26 value bytes).
 *
 * Time is an argument: the owner asks for the next due time (sitl_log_next_due) and runs the
 * blocks due at that time (sitl_log_run_due), interleaved with its other events. A block started
 * at t with period P emits at t + P, t + 2P, ... stamped with its scheduled time in ms.
 * Raw-memory variables (varId 0xFFFF) do not exist in a SITL and are refused with ENOENT.
 */
#ifndef SITL_LOGSYS_H
#define SITL_LOGSYS_H

#include <stdbool.h>
#include <stdint.h>

#include "crtp.h"
#include "registry.h"

#define SITL_LOG_MAX_BLOCKS 16u
#define SITL_LOG_MAX_OPS 128u
#define SITL_LOG_MAX_LEN 26u

/* log.c's errno values as cflib knows them */
enum {
  SITL_ENOENT = 2,
  SITL_E2BIG = 7,
  SITL_ENOEXEC = 8,
  SITL_ENOMEM = 12,
  SITL_EACCES = 13,
  SITL_EEXIST = 17,
  SITL_EINVAL = 22,
};

typedef struct {
  uint16_t var;   /* TOC id */
  uint8_t fetch;  /* fetch-as log type */
} sitl_log_op_t;

typedef struct {
  bool used;
  bool running;
  uint8_t id;
  uint8_t nops;
  uint8_t len;          /* value bytes */
  uint32_t period_us;
  uint64_t next_due_us;
  sitl_log_op_t ops[SITL_LOG_MAX_LEN];
} sitl_log_block_t;

typedef struct {
  const sitl_log_var_t *vars;
  uint16_t nvars;
  void *base;
  uint32_t crc;
  uint16_t ops_used;
  uint32_t samples;     /* data packets emitted */
  uint32_t skipped;     /* samples skipped by sitl_log_resync */
  sitl_log_block_t blocks[SITL_LOG_MAX_BLOCKS];
} sitl_log_t;

/* 0 on success; -1 - i if row i has a bad name or type. */
int sitl_log_init(sitl_log_t *l, const sitl_log_var_t *vars, uint16_t nvars, void *base);
/* Handles one port-5 packet received at now_us; replies go to out. */
void sitl_log_handle(sitl_log_t *l, const crtp_packet_t *rx, uint64_t now_us, const crtp_sink_t *out);
/* Stops and deletes every block (log RESET, or the link went away). */
void sitl_log_reset(sitl_log_t *l);
/* Earliest due time of a running block; false if none runs. */
bool sitl_log_next_due(const sitl_log_t *l, uint64_t *t_us);
/* Emits one sample of every running block due at or before t_us and reschedules it. */
void sitl_log_run_due(sitl_log_t *l, uint64_t t_us, const crtp_sink_t *out);
/* Real time only: drops whole periods of blocks lagging more than max_lag_us behind now_us. */
void sitl_log_resync(sitl_log_t *l, uint64_t now_us, uint64_t max_lag_us);

#endif
