/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "logsys.h"

#include <string.h>

#include "link_le.h"

enum { LOG_CH_TOC = 0, LOG_CH_CONTROL = 1, LOG_CH_DATA = 2 };
enum {
  CTRL_DELETE = 2,
  CTRL_START = 3,
  CTRL_STOP = 4,
  CTRL_RESET = 5,
  CTRL_CREATE_V2 = 6,
  CTRL_APPEND_V2 = 7,
  CTRL_START_V2 = 8,
};
#define MEMORY_VAR_ID 0xFFFFu
#define OP_SETTING_LEN 3u

int sitl_log_init(sitl_log_t *l, const sitl_log_var_t *vars, uint16_t nvars, void *base)
{
  memset(l, 0, sizeof(*l));
  l->vars = vars;
  l->nvars = nvars;
  l->base = base;
  for (uint16_t i = 0; i < nvars; i++) {
    uint8_t size = sitl_log_type_size(vars[i].toc.type);
    if (sitl_toc_entry_check(&vars[i].toc) != 0 || size == 0 || vars[i].toc.type == SITL_LOG_FP16 ||
        (vars[i].get == NULL && vars[i].size != size)) {
      return -1 - (int)i;
    }
    l->crc = sitl_toc_crc_add(l->crc, &vars[i].toc);
  }
  return 0;
}

static sitl_log_block_t *find_block(sitl_log_t *l, uint8_t id)
{
  for (unsigned i = 0; i < SITL_LOG_MAX_BLOCKS; i++) {
    if (l->blocks[i].used && l->blocks[i].id == id) {
      return &l->blocks[i];
    }
  }
  return NULL;
}

static void delete_block(sitl_log_t *l, sitl_log_block_t *b)
{
  l->ops_used = (uint16_t)(l->ops_used - b->nops);
  memset(b, 0, sizeof(*b));
}

void sitl_log_reset(sitl_log_t *l)
{
  for (unsigned i = 0; i < SITL_LOG_MAX_BLOCKS; i++) {
    if (l->blocks[i].used) {
      delete_block(l, &l->blocks[i]);
    }
  }
}

static void handle_toc(const sitl_log_t *l, const crtp_packet_t *rx, const crtp_sink_t *out)
{
  static const uint8_t limits[2] = {SITL_LOG_MAX_BLOCKS, SITL_LOG_MAX_OPS};
  crtp_packet_t pk;
  /* only the low nibble of the type goes out (log.c masks the by-function/core flags) */
  if (sitl_toc_reply(rx, l->vars, sizeof(l->vars[0]), l->nvars, l->crc, 0x0Fu, limits, 2, &pk)) {
    crtp_send(out, &pk);
  }
}

/* Appends the (type, varId) settings of rx->data[2..] to block b; returns an errno. */
static uint8_t append_ops(sitl_log_t *l, sitl_log_block_t *b, const crtp_packet_t *rx)
{
  unsigned n = rx->size >= 2 ? (rx->size - 2u) / OP_SETTING_LEN : 0u;
  for (unsigned i = 0; i < n; i++) {
    const uint8_t *s = &rx->data[2 + OP_SETTING_LEN * i];
    uint8_t fetch = s[0] & 0x0Fu;
    uint16_t var = (uint16_t)link_le_get(&s[1], 2);
    uint8_t size = sitl_log_type_size(fetch);
    if (size == 0) {
      return SITL_EINVAL;
    }
    if (b->len + size > SITL_LOG_MAX_LEN) {
      return SITL_E2BIG;
    }
    if (l->ops_used >= SITL_LOG_MAX_OPS) {
      return SITL_ENOMEM;
    }
    if (var == MEMORY_VAR_ID || var >= l->nvars) {
      return SITL_ENOENT;
    }
    b->ops[b->nops].var = var;
    b->ops[b->nops].fetch = fetch;
    b->nops++;
    b->len = (uint8_t)(b->len + size);
    l->ops_used++;
  }
  return 0;
}

static uint8_t create_block(sitl_log_t *l, const crtp_packet_t *rx)
{
  uint8_t id = rx->data[1];
  if (find_block(l, id) != NULL) {
    return SITL_EEXIST;
  }
  for (unsigned i = 0; i < SITL_LOG_MAX_BLOCKS; i++) {
    if (!l->blocks[i].used) {
      l->blocks[i].used = true;
      l->blocks[i].id = id;
      return append_ops(l, &l->blocks[i], rx);
    }
  }
  return SITL_ENOMEM;
}

static void emit_block(sitl_log_t *l, const sitl_log_block_t *b, uint64_t t_us, const crtp_sink_t *out)
{
  crtp_packet_t pk;
  crtp_init(&pk, CRTP_PORT_LOG, LOG_CH_DATA);
  uint32_t ts = (uint32_t)((t_us / 1000u) & 0xFFFFFFu);
  pk.data[0] = b->id;
  link_le_put(&pk.data[1], ts, 3);
  pk.size = 4;
  for (unsigned k = 0; k < b->nops; k++) {
    const sitl_log_op_t *op = &b->ops[k];
    sitl_value_t v = sitl_log_var_read(&l->vars[op->var], l->base, t_us);
    sitl_log_value_encode(v, op->fetch, &pk.data[pk.size]);
    pk.size = (uint8_t)(pk.size + sitl_log_type_size(op->fetch));
  }
  l->samples++;
  crtp_send(out, &pk);
}

static uint8_t start_block(sitl_log_t *l, uint8_t id, uint32_t period_ms, uint64_t now_us, bool *single_shot)
{
  sitl_log_block_t *b = find_block(l, id);
  if (b == NULL) {
    return SITL_ENOENT;
  }
  if (period_ms == 0) {
    *single_shot = true;
    return 0;
  }
  b->running = true;
  b->period_us = period_ms * 1000u;
  b->next_due_us = now_us + b->period_us;
  return 0;
}

static void handle_control(sitl_log_t *l, const crtp_packet_t *rx, uint64_t now_us, const crtp_sink_t *out)
{
  crtp_packet_t pk;
  crtp_init(&pk, CRTP_PORT_LOG, LOG_CH_CONTROL);
  uint8_t cmd = rx->size >= 1 ? rx->data[0] : 0;
  uint8_t id = rx->size >= 2 ? rx->data[1] : 0;
  uint8_t ret = SITL_ENOEXEC;
  bool single_shot = false;
  bool has_id = rx->size >= 2;
  sitl_log_block_t *b;

  switch (cmd) {
    case CTRL_RESET:
      sitl_log_reset(l);
      ret = 0;
      break;
    case CTRL_CREATE_V2:
      ret = has_id ? create_block(l, rx) : SITL_EINVAL;
      break;
    case CTRL_APPEND_V2:
      b = has_id ? find_block(l, id) : NULL;
      ret = !has_id ? SITL_EINVAL : (b == NULL ? SITL_ENOENT : append_ops(l, b, rx));
      break;
    case CTRL_START:
      ret = rx->size >= 3 ? start_block(l, id, 10u * rx->data[2], now_us, &single_shot) : SITL_EINVAL;
      break;
    case CTRL_START_V2:
      ret = rx->size >= 4 ? start_block(l, id, (uint32_t)link_le_get(&rx->data[2], 2), now_us, &single_shot)
                          : SITL_EINVAL;
      break;
    case CTRL_STOP:
      b = has_id ? find_block(l, id) : NULL;
      if (b != NULL) {
        b->running = false;
      }
      ret = !has_id ? SITL_EINVAL : (b == NULL ? SITL_ENOENT : 0);
      break;
    case CTRL_DELETE:
      b = has_id ? find_block(l, id) : NULL;
      if (b != NULL) {
        delete_block(l, b);
      }
      ret = !has_id ? SITL_EINVAL : (b == NULL ? SITL_ENOENT : 0);
      break;
    default:
      break;
  }
  pk.data[0] = cmd;
  pk.data[1] = id;
  pk.data[2] = ret;
  pk.size = 3;
  crtp_send(out, &pk);
  if (single_shot) {
    emit_block(l, find_block(l, id), now_us, out);
  }
}

void sitl_log_handle(sitl_log_t *l, const crtp_packet_t *rx, uint64_t now_us, const crtp_sink_t *out)
{
  if (rx->channel == LOG_CH_TOC) {
    handle_toc(l, rx, out);
  } else if (rx->channel == LOG_CH_CONTROL) {
    handle_control(l, rx, now_us, out);
  }
}

bool sitl_log_next_due(const sitl_log_t *l, uint64_t *t_us)
{
  bool any = false;
  for (unsigned i = 0; i < SITL_LOG_MAX_BLOCKS; i++) {
    const sitl_log_block_t *b = &l->blocks[i];
    if (b->used && b->running && (!any || b->next_due_us < *t_us)) {
      *t_us = b->next_due_us;
      any = true;
    }
  }
  return any;
}

void sitl_log_run_due(sitl_log_t *l, uint64_t t_us, const crtp_sink_t *out)
{
  for (unsigned i = 0; i < SITL_LOG_MAX_BLOCKS; i++) {
    sitl_log_block_t *b = &l->blocks[i];
    if (b->used && b->running && b->next_due_us <= t_us) {
      emit_block(l, b, b->next_due_us, out);
      b->next_due_us += b->period_us;
    }
  }
}

void sitl_log_resync(sitl_log_t *l, uint64_t now_us, uint64_t max_lag_us)
{
  for (unsigned i = 0; i < SITL_LOG_MAX_BLOCKS; i++) {
    sitl_log_block_t *b = &l->blocks[i];
    if (b->used && b->running && b->next_due_us + max_lag_us < now_us) {
      uint64_t periods = (now_us - max_lag_us - b->next_due_us + b->period_us - 1u) / b->period_us;
      b->next_due_us += periods * b->period_us;
      l->skipped += (uint32_t)periods;
    }
  }
}
