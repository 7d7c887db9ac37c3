/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "registry.h"

#include <math.h>
#include <string.h>

#include "link_crc32.h"
#include "link_le.h"

uint8_t sitl_log_type_size(uint8_t type)
{
  switch (type) {
    case SITL_LOG_UINT8:
    case SITL_LOG_INT8:
      return 1;
    case SITL_LOG_UINT16:
    case SITL_LOG_INT16:
    case SITL_LOG_FP16:
      return 2;
    case SITL_LOG_UINT32:
    case SITL_LOG_INT32:
    case SITL_LOG_FLOAT:
      return 4;
    default:
      return 0;
  }
}

uint8_t sitl_param_type_size(uint8_t type)
{
  switch (type & SITL_PARAM_TYPE_MASK) {
    case SITL_PARAM_INT8:
    case SITL_PARAM_UINT8:
      return 1;
    case SITL_PARAM_INT16:
    case SITL_PARAM_UINT16:
      return 2;
    case SITL_PARAM_INT32:
    case SITL_PARAM_UINT32:
    case SITL_PARAM_FLOAT:
      return 4;
    default:
      return 0;
  }
}

int sitl_toc_entry_check(const sitl_toc_entry_t *e)
{
  if (e->group == NULL || e->name == NULL) {
    return -1;
  }
  size_t g = strlen(e->group), n = strlen(e->name);
  if (g == 0 || n == 0 || g + n + 2 > SITL_TOC_NAME_MAX) {
    return -1;
  }
  return 0;
}

uint32_t sitl_toc_crc_add(uint32_t crc, const sitl_toc_entry_t *e)
{
  static const uint8_t nul = 0;
  crc = link_crc32(crc, &e->type, 1);
  crc = link_crc32(crc, (const uint8_t *)e->group, strlen(e->group));
  crc = link_crc32(crc, &nul, 1);
  crc = link_crc32(crc, (const uint8_t *)e->name, strlen(e->name));
  return link_crc32(crc, &nul, 1);
}

enum { TOC_GET_ITEM_V2 = 2, TOC_GET_INFO_V2 = 3 };

bool sitl_toc_reply(const crtp_packet_t *rx, const void *rows, size_t stride, uint16_t count, uint32_t crc,
                    uint8_t type_mask, const uint8_t *extra, uint8_t extra_len, crtp_packet_t *reply)
{
  crtp_init(reply, rx->port, rx->channel);
  if (rx->size < 1 || (rx->data[0] != TOC_GET_INFO_V2 && rx->data[0] != TOC_GET_ITEM_V2)) {
    return false;
  }
  reply->data[0] = rx->data[0];
  if (rx->data[0] == TOC_GET_INFO_V2) {
    link_le_put(&reply->data[1], count, 2);
    link_le_put(&reply->data[3], crc, 4);
    if (extra_len > 0) {
      memcpy(&reply->data[7], extra, extra_len);
    }
    reply->size = (uint8_t)(7u + extra_len);
    return true;
  }
  uint16_t id = rx->size >= 3 ? (uint16_t)link_le_get(&rx->data[1], 2) : 0xFFFFu;
  if (id >= count) {
    reply->size = 1;
    return true;
  }
  const sitl_toc_entry_t *e = (const sitl_toc_entry_t *)(const void *)((const uint8_t *)rows + stride * id);
  size_t g = strlen(e->group), n = strlen(e->name);
  link_le_put(&reply->data[1], id, 2);
  reply->data[3] = (uint8_t)(e->type & type_mask);
  memcpy(&reply->data[4], e->group, g + 1);
  memcpy(&reply->data[4 + g + 1], e->name, n + 1);
  reply->size = (uint8_t)(4 + g + 1 + n + 1);
  return true;
}

sitl_value_t sitl_log_var_read(const sitl_log_var_t *v, void *base, uint64_t now_us)
{
  uint8_t raw[4] = {0};
  if (v->get != NULL) {
    v->get(base, now_us, raw);
  } else {
    memcpy(raw, (const uint8_t *)base + v->offset, sitl_log_type_size(v->toc.type));
  }
  sitl_value_t out = {false, 0.0f, 0};
  switch (v->toc.type) {
    case SITL_LOG_UINT8: { uint8_t x; memcpy(&x, raw, 1); out.i = x; break; }
    case SITL_LOG_INT8: { int8_t x; memcpy(&x, raw, 1); out.i = x; break; }
    case SITL_LOG_UINT16: { uint16_t x; memcpy(&x, raw, 2); out.i = x; break; }
    case SITL_LOG_INT16: { int16_t x; memcpy(&x, raw, 2); out.i = x; break; }
    case SITL_LOG_UINT32: { uint32_t x; memcpy(&x, raw, 4); out.i = x; break; }
    case SITL_LOG_INT32: { int32_t x; memcpy(&x, raw, 4); out.i = x; break; }
    case SITL_LOG_FLOAT: {
      memcpy(&out.f, raw, 4);
      out.is_float = true;
      break;
    }
    default:
      break;
  }
  return out;
}

static int64_t float_to_int(float f)
{
  if (isnan(f)) {
    return 0;
  }
  if (f >= 2147483647.0f) {
    return INT32_MAX;
  }
  if (f <= -2147483648.0f) {
    return INT32_MIN;
  }
  return (int64_t)f;
}

uint16_t sitl_float_to_half(float f)
{
  uint32_t x;
  memcpy(&x, &f, 4);
  uint16_t sign = (uint16_t)((x >> 16) & 0x8000u);
  uint32_t exp = (x >> 23) & 0xFFu;
  uint32_t man = x & 0x7FFFFFu;
  if (exp == 0xFFu) {
    return (uint16_t)(sign | 0x7C00u | (man != 0 ? 0x200u : 0u));
  }
  int32_t e = (int32_t)exp - 127 + 15;
  if (e >= 31) {
    return (uint16_t)(sign | 0x7C00u);
  }
  if (e <= 0) {
    if (e < -10) {
      return sign;
    }
    /* Subnormal half: shift the mantissa with its implicit bit, round to nearest even. */
    uint32_t m = man | 0x800000u;
    uint32_t shift = (uint32_t)(14 - e);
    uint32_t half = m >> shift;
    uint32_t rem = m & ((1u << shift) - 1u);
    uint32_t mid = 1u << (shift - 1u);
    if (rem > mid || (rem == mid && (half & 1u) != 0)) {
      half++;
    }
    return (uint16_t)(sign | half);
  }
  uint32_t half = ((uint32_t)e << 10) | (man >> 13);
  uint32_t rem = man & 0x1FFFu;
  if (rem > 0x1000u || (rem == 0x1000u && (half & 1u) != 0)) {
    half++; /* may carry into the exponent, up to infinity: still correct */
  }
  return (uint16_t)(sign | half);
}

void sitl_log_value_encode(sitl_value_t value, uint8_t fetch, uint8_t *out)
{
  if (fetch == SITL_LOG_FLOAT || fetch == SITL_LOG_FP16) {
    float f = value.is_float ? value.f : (float)value.i;
    if (fetch == SITL_LOG_FLOAT) {
      memcpy(out, &f, 4);
    } else {
      uint16_t h = sitl_float_to_half(f);
      out[0] = (uint8_t)(h & 0xFFu);
      out[1] = (uint8_t)(h >> 8);
    }
    return;
  }
  uint64_t u = (uint64_t)(value.is_float ? float_to_int(value.f) : value.i);
  uint8_t n = sitl_log_type_size(fetch);
  for (uint8_t k = 0; k < n; k++) {
    out[k] = (uint8_t)(u >> (8u * k));
  }
}
