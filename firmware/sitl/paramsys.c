/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "paramsys.h"

#include <string.h>

#include "link_le.h"
#include "logsys.h"

enum { CH_TOC = 0, CH_READ = 1, CH_WRITE = 2, CH_MISC = 3 };
enum {
  MISC_SET_BY_NAME = 0,
  MISC_VALUE_UPDATED = 1,
  MISC_GET_EXTENDED_TYPE = 2,
  MISC_PERSISTENT_STORE = 3,
  MISC_PERSISTENT_GET_STATE = 4,
  MISC_PERSISTENT_CLEAR = 5,
  MISC_GET_DEFAULT_VALUE = 6,
  MISC_GET_EXTENDED_TYPE_V2 = 7,
  MISC_GET_DEFAULT_VALUE_V2 = 8,
};

int sitl_param_init(sitl_param_t *p, const sitl_param_var_t *vars, uint16_t nvars, void *base,
                    sitl_param_changed_fn changed, void *changed_ctx)
{
  memset(p, 0, sizeof(*p));
  if (nvars > SITL_PARAM_MAX) {
    return -1000;
  }
  p->vars = vars;
  p->nvars = nvars;
  p->base = base;
  p->changed = changed;
  p->changed_ctx = changed_ctx;
  for (uint16_t i = 0; i < nvars; i++) {
    uint8_t size = sitl_param_type_size(vars[i].toc.type);
    if (sitl_toc_entry_check(&vars[i].toc) != 0 || size == 0 || vars[i].size != size) {
      return -1 - (int)i;
    }
    memcpy(p->defaults[i], (const uint8_t *)base + vars[i].offset, size);
    p->crc = sitl_toc_crc_add(p->crc, &vars[i].toc);
  }
  return 0;
}

static uint8_t *value_ptr(const sitl_param_t *p, uint16_t id)
{
  return (uint8_t *)p->base + p->vars[id].offset;
}

static uint8_t size_of(const sitl_param_t *p, uint16_t id)
{
  return sitl_param_type_size(p->vars[id].toc.type);
}

static void put_id(uint8_t *d, uint16_t id)
{
  link_le_put(d, id, 2);
}

static void send_value_updated(const sitl_param_t *p, uint16_t id, const crtp_sink_t *out)
{
  crtp_packet_t pk;
  crtp_init(&pk, CRTP_PORT_PARAM, CH_MISC);
  pk.data[0] = MISC_VALUE_UPDATED;
  put_id(&pk.data[1], id);
  memcpy(&pk.data[3], value_ptr(p, id), size_of(p, id));
  pk.size = (uint8_t)(3 + size_of(p, id));
  crtp_send(out, &pk);
}

/* Stores value into param id unless its check refuses it; true if stored. */
static bool store(sitl_param_t *p, uint16_t id, const uint8_t *value)
{
  const sitl_param_var_t *v = &p->vars[id];
  uint8_t aligned[4] = {0};
  memcpy(aligned, value, size_of(p, id));
  if (v->check != NULL && !v->check(aligned)) {
    p->refused++;
    return false;
  }
  memcpy(value_ptr(p, id), aligned, size_of(p, id));
  if (p->changed != NULL) {
    p->changed(p->changed_ctx, id);
  }
  return true;
}

static void handle_toc(const sitl_param_t *p, const crtp_packet_t *rx, const crtp_sink_t *out)
{
  crtp_packet_t pk;
  if (sitl_toc_reply(rx, p->vars, sizeof(p->vars[0]), p->nvars, p->crc, 0xFFu, NULL, 0, &pk)) {
    crtp_send(out, &pk);
  }
}

static void handle_read(const sitl_param_t *p, const crtp_packet_t *rx, const crtp_sink_t *out)
{
  if (rx->size < 2) {
    return;
  }
  crtp_packet_t pk;
  crtp_init(&pk, CRTP_PORT_PARAM, CH_READ);
  uint16_t id = (uint16_t)link_le_get(rx->data, 2);
  put_id(pk.data, id);
  if (id >= p->nvars) {
    pk.data[2] = SITL_ENOENT;
    pk.size = 3;
  } else {
    pk.data[2] = 0;
    memcpy(&pk.data[3], value_ptr(p, id), size_of(p, id));
    pk.size = (uint8_t)(3 + size_of(p, id));
  }
  crtp_send(out, &pk);
}

static void handle_write(sitl_param_t *p, const crtp_packet_t *rx, const crtp_sink_t *out)
{
  if (rx->size < 2) {
    return;
  }
  crtp_packet_t pk;
  crtp_init(&pk, CRTP_PORT_PARAM, CH_WRITE);
  uint16_t id = (uint16_t)link_le_get(rx->data, 2);
  put_id(pk.data, id);
  if (id >= p->nvars || rx->size != 2u + size_of(p, id)) {
    pk.data[2] = id >= p->nvars ? SITL_ENOENT : SITL_EINVAL;
    pk.size = 3;
    crtp_send(out, &pk);
    return;
  }
  if ((p->vars[id].toc.type & SITL_PARAM_RONLY) != 0) {
    return;
  }
  bool stored = store(p, id, &rx->data[2]);
  crtp_send(out, rx); /* the reply echoes the request exactly */
  if (!stored) {
    send_value_updated(p, id, out);
  }
}

static int find_by_name(const sitl_param_t *p, const char *group, const char *name)
{
  for (uint16_t i = 0; i < p->nvars; i++) {
    if (strcmp(p->vars[i].toc.group, group) == 0 && strcmp(p->vars[i].toc.name, name) == 0) {
      return i;
    }
  }
  return -1;
}

static void handle_set_by_name(sitl_param_t *p, const crtp_packet_t *rx, const crtp_sink_t *out)
{
  /* [0, group, 0, name, 0, type, value]: both strings must be terminated inside the packet. */
  char group[CRTP_MAX_DATA], name[CRTP_MAX_DATA];
  const uint8_t *end = rx->data + rx->size;
  const uint8_t *g = rx->data + 1;
  const uint8_t *gz = g < end ? memchr(g, 0, (size_t)(end - g)) : NULL;
  const uint8_t *n = gz != NULL ? gz + 1 : NULL;
  const uint8_t *nz = n != NULL && n < end ? memchr(n, 0, (size_t)(end - n)) : NULL;
  if (nz == NULL || nz + 1 >= end) {
    return;
  }
  memcpy(group, g, (size_t)(gz - g) + 1);
  memcpy(name, n, (size_t)(nz - n) + 1);
  uint8_t type = nz[1];
  const uint8_t *value = nz + 2;
  size_t value_len = (size_t)(end - value);
  uint8_t result = 0;
  int id = find_by_name(p, group, name);
  if (id < 0) {
    result = SITL_ENOENT;
  } else if (type != (p->vars[id].toc.type & (uint8_t)~(SITL_PARAM_CORE | SITL_PARAM_RONLY))) {
    result = SITL_EINVAL;
  } else if ((p->vars[id].toc.type & SITL_PARAM_RONLY) != 0) {
    result = SITL_EACCES;
  } else if (value_len != size_of(p, (uint16_t)id) || !store(p, (uint16_t)id, value)) {
    result = SITL_EINVAL;
  }
  crtp_packet_t pk = *rx;
  pk.size = (uint8_t)(nz - rx->data + 2);
  pk.data[pk.size - 1] = result;
  crtp_send(out, &pk);
}

static void handle_misc(sitl_param_t *p, const crtp_packet_t *rx, const crtp_sink_t *out)
{
  if (rx->size < 1) {
    return;
  }
  uint8_t cmd = rx->data[0];
  if (cmd == MISC_SET_BY_NAME) {
    handle_set_by_name(p, rx, out);
    return;
  }
  if (rx->size < 3 || cmd == MISC_VALUE_UPDATED || cmd > MISC_GET_DEFAULT_VALUE_V2) {
    return;
  }
  uint16_t id = (uint16_t)link_le_get(&rx->data[1], 2);
  crtp_packet_t pk;
  crtp_init(&pk, CRTP_PORT_PARAM, CH_MISC);
  pk.data[0] = cmd;
  put_id(&pk.data[1], id);
  pk.data[3] = SITL_ENOENT;
  pk.size = 4;
  bool known = id < p->nvars;
  if (known && cmd == MISC_GET_DEFAULT_VALUE) {
    memcpy(&pk.data[3], p->defaults[id], size_of(p, id));
    pk.size = (uint8_t)(3 + size_of(p, id));
  } else if (known && cmd == MISC_GET_DEFAULT_VALUE_V2) {
    pk.data[3] = 0;
    memcpy(&pk.data[4], p->defaults[id], size_of(p, id));
    pk.size = (uint8_t)(4 + size_of(p, id));
  }
  /* Extended type (v1 and v2) and the persistent commands: no row is extended or persistent. */
  crtp_send(out, &pk);
}

void sitl_param_handle(sitl_param_t *p, const crtp_packet_t *rx, const crtp_sink_t *out)
{
  switch (rx->channel) {
    case CH_TOC:
      handle_toc(p, rx, out);
      break;
    case CH_READ:
      handle_read(p, rx, out);
      break;
    case CH_WRITE:
      handle_write(p, rx, out);
      break;
    default:
      handle_misc(p, rx, out);
      break;
  }
}
