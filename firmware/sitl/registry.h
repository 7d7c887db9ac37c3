/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Generic log and param tables: every variable the SITL drone exposes over CRTP is one row
 * (group, name, type, and where its value lives), declared in one place (sitl_vars.c).
 *
 * Values live in one "base" struct handed to the log/param subsystems: a row names its field
 * by offset (offsetof), or, for log variables computed on read (statsCnt rates, setpoint
 * fields), by a getter that gets the base and the current time.
 *
 * TOC wire rules (docs/crtp_cflib.md §4): ids are 0..n-1 in table order; a TOC item reply is
 * [cmd, id u16, type, group, 0, name, 0] with group + name + 2 <= 26 characters.
 * TOC CRC: CRC-32 (zlib) over, for each row in order, [type byte][group][0x00][name][0x00].
 * It changes whenever a row is added, removed, renamed, retyped or reordered.
 */
#ifndef SITL_REGISTRY_H
#define SITL_REGISTRY_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "crtp.h"

/* Log TOC type codes (stored-as and fetch-as). */
enum {
  SITL_LOG_UINT8 = 1,
  SITL_LOG_UINT16 = 2,
  SITL_LOG_UINT32 = 3,
  SITL_LOG_INT8 = 4,
  SITL_LOG_INT16 = 5,
  SITL_LOG_INT32 = 6,
  SITL_LOG_FLOAT = 7,
  SITL_LOG_FP16 = 8,
};

/* Param type byte: low nibble = type, plus flags. */
enum {
  SITL_PARAM_INT8 = 0x00,
  SITL_PARAM_INT16 = 0x01,
  SITL_PARAM_INT32 = 0x02,
  SITL_PARAM_FLOAT = 0x06,
  SITL_PARAM_UINT8 = 0x08,
  SITL_PARAM_UINT16 = 0x09,
  SITL_PARAM_UINT32 = 0x0A,
  SITL_PARAM_TYPE_MASK = 0x0F,
  SITL_PARAM_CORE = 0x20,
  SITL_PARAM_RONLY = 0x40,
};

#define SITL_TOC_NAME_MAX 26u  /* group + name + 2 NULs */

typedef struct {
  const char *group;
  const char *name;
  uint8_t type;  /* log type code, or param type byte with flags */
} sitl_toc_entry_t;

/* Writes the value of a by-function log variable (its stored type) into out. The base is not
 * const: like statsCntRateLogger, a rate is recomputed (and cached) when it is read. */
typedef void (*sitl_log_getter_fn)(void *base, uint64_t now_us, void *out);

typedef struct {
  sitl_toc_entry_t toc;
  size_t offset;              /* field in the base struct, when get is NULL */
  size_t size;                /* sizeof that field (checked against the type at init) */
  sitl_log_getter_fn get;     /* by-function variable, or NULL */
} sitl_log_var_t;

/* Accepts or refuses a value about to be written (the param's stored type); NULL = any. */
typedef bool (*sitl_param_check_fn)(const void *value);

typedef struct {
  sitl_toc_entry_t toc;
  size_t offset;              /* field in the base struct */
  size_t size;                /* sizeof that field (checked against the type at init) */
  sitl_param_check_fn check;
} sitl_param_var_t;

/* Values are copied to and from CRTP payloads as they lie in memory, as the firmware does on its
 * (little-endian) Cortex-M4: the host must be little-endian too. */
_Static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "CRTP values are little-endian");
_Static_assert(offsetof(sitl_log_var_t, toc) == 0, "sitl_toc_reply needs the entry first");
_Static_assert(offsetof(sitl_param_var_t, toc) == 0, "sitl_toc_reply needs the entry first");

/* A value read from a log variable, as the firmware's log.c keeps it before conversion. */
typedef struct {
  bool is_float;
  float f;
  int64_t i;
} sitl_value_t;

/* Bytes of a log type (0 for an invalid code). */
uint8_t sitl_log_type_size(uint8_t type);
/* Bytes of a param type byte (flags ignored; 0 for an unsupported type). */
uint8_t sitl_param_type_size(uint8_t type);

/* 0 if the entry's names are non-empty and fit a TOC item reply, else -1. */
int sitl_toc_entry_check(const sitl_toc_entry_t *e);
/* Chains entry e into the TOC CRC (start from 0). */
uint32_t sitl_toc_crc_add(uint32_t crc, const sitl_toc_entry_t *e);
/* The TOC v2 commands of channel 0, shared by the log and param ports: GET_INFO_V2 gets
 * [0x03, count u16, crc u32] followed by extra_len extra bytes (log: max blocks, max ops),
 * GET_ITEM_V2 [0x02, id u16] gets [0x02, id u16, type & type_mask, group, 0, name, 0] (exact
 * length) or [0x02] for an id out of range. rows is the table: count rows of stride bytes, each
 * starting with its sitl_toc_entry_t. Writes *reply (port and channel of rx) and returns true, or
 * returns false for any other command (no answer, as the firmware). */
bool sitl_toc_reply(const crtp_packet_t *rx, const void *rows, size_t stride, uint16_t count, uint32_t crc,
                    uint8_t type_mask, const uint8_t *extra, uint8_t extra_len, crtp_packet_t *reply);

/* Reads a log variable (stored type) from base at time now_us. */
sitl_value_t sitl_log_var_read(const sitl_log_var_t *v, void *base, uint64_t now_us);
/* Encodes value as log type fetch, the way log.c converts (integers truncated to their low
 * bytes, float -> int by truncation toward zero, saturated; FP16 as IEEE half). Writes
 * sitl_log_type_size(fetch) bytes. */
void sitl_log_value_encode(sitl_value_t value, uint8_t fetch, uint8_t *out);
/* IEEE-754 binary32 -> binary16, round to nearest even, overflow to infinity, NaN kept. */
uint16_t sitl_float_to_half(float f);

#endif
