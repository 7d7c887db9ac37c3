/* SPDX-License-Identifier: GPL-3.0-or-later */
/* TDoA3 frame decoder; the accepted format and every check are documented in tdoa3_decode.h. */
#include "tdoa3_decode.h"

#include <math.h>
#include <string.h>

#define TDOA3_HEADER_LEN 7u        /* type, seq, txTimeStamp u32, remoteCount */
#define REMOTE_SHORT_LEN 6u        /* id, seq, rxTimeStamp u32 */
#define REMOTE_FULL_LEN 8u         /* ... + distance u16 */
#define REMOTE_HAS_TOF 0x80u
#define LPP_HEADER_SHORT 0xF0u
#define LPP_SHORT_ANCHOR_POS 0x01u
#define LPP_POSITION_LEN 12u       /* 3 x float32 */

_Static_assert(UWB_MAC_HEADER_LEN + TDOA3_HEADER_LEN + UWB_TDOA3_MAX_REMOTES * REMOTE_SHORT_LEN <=
                   UWB_FRAME_MAX_LEN,
               "UWB_TDOA3_MAX_REMOTES short entries must fit in a maximal frame");
_Static_assert(UWB_MAC_HEADER_LEN + TDOA3_HEADER_LEN + (UWB_TDOA3_MAX_REMOTES + 1u) * REMOTE_SHORT_LEN >
                   UWB_FRAME_MAX_LEN,
               "a maximal frame cannot hold more than UWB_TDOA3_MAX_REMOTES entries");

static uint16_t read_u16(const uint8_t *p) {
  return (uint16_t)((unsigned)p[0] | ((unsigned)p[1] << 8));
}

static uint32_t read_u32(const uint8_t *p) {
  return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static float read_f32(const uint8_t *p) {
  const uint32_t bits = read_u32(p);
  float value;
  memcpy(&value, &bits, sizeof value);
  return value;
}

/* The appended LPP, from payload[at..n). */
static int decode_lpp(const uint8_t *payload, size_t at, size_t n, uwb_tdoa3_t *out) {
  if (at >= n || payload[at] != LPP_HEADER_SHORT) {
    return UWB_TDOA3_OK; /* nothing, or bytes the tag ignores */
  }
  if (at + 1u >= n) {
    return UWB_TDOA3_ERR_LPP_TYPE;
  }
  if (payload[at + 1u] != LPP_SHORT_ANCHOR_POS) {
    return UWB_TDOA3_OK; /* another LPP type: the tag ignores it */
  }
  const size_t data = at + 2u;
  if (n - data < LPP_POSITION_LEN) {
    return UWB_TDOA3_ERR_LPP_POSITION;
  }
  for (size_t i = 0; i < 3u; i++) {
    const float v = read_f32(&payload[data + 4u * i]);
    if (!(fabsf(v) <= UWB_MAX_ANCHOR_COORD)) { /* false for NaN too */
      return UWB_TDOA3_ERR_LPP_POSITION;
    }
    out->position[i] = v;
  }
  out->has_position = true;
  return UWB_TDOA3_OK;
}

int uwb_tdoa3_decode(const uint8_t *frame, size_t len, uwb_tdoa3_t *out) {
  if (frame == NULL || out == NULL) {
    return UWB_TDOA3_ERR_ARG;
  }
  memset(out, 0, sizeof *out);
  if (len < UWB_MAC_HEADER_LEN + 1u) {
    return UWB_TDOA3_ERR_MAC_HEADER;
  }
  if (len > UWB_FRAME_MAX_LEN) {
    return UWB_TDOA3_ERR_FRAME_LEN;
  }
  const uint8_t *payload = &frame[UWB_MAC_HEADER_LEN];
  const size_t n = len - UWB_MAC_HEADER_LEN;
  if (payload[0] != UWB_PACKET_TYPE_TDOA3) {
    return UWB_TDOA3_ERR_TYPE;
  }
  if (n < TDOA3_HEADER_LEN) {
    return UWB_TDOA3_ERR_HEADER;
  }
  out->anchor_id = frame[UWB_MAC_SOURCE_OFFSET];
  out->seq = payload[1];
  out->tx_time = read_u32(&payload[2]);
  const uint8_t count = payload[6];

  size_t at = TDOA3_HEADER_LEN;
  for (uint8_t i = 0; i < count; i++) {
    out->remote_count = i;
    /* i < UWB_TDOA3_MAX_REMOTES is implied by the static assertions above and the length check,
     * but is tested so that the array index never depends on that arithmetic. */
    if (i >= UWB_TDOA3_MAX_REMOTES || n - at < REMOTE_SHORT_LEN) {
      return UWB_TDOA3_ERR_REMOTES;
    }
    uwb_remote_t *r = &out->remotes[i];
    r->id = payload[at];
    r->has_tof = (payload[at + 1u] & REMOTE_HAS_TOF) != 0u;
    r->seq = (uint8_t)(payload[at + 1u] & (uint8_t)~REMOTE_HAS_TOF);
    r->rx_time = read_u32(&payload[at + 2u]);
    if (r->has_tof) {
      if (n - at < REMOTE_FULL_LEN) {
        return UWB_TDOA3_ERR_REMOTES;
      }
      r->tof = read_u16(&payload[at + 6u]);
      at += REMOTE_FULL_LEN;
    } else {
      at += REMOTE_SHORT_LEN;
    }
  }
  out->remote_count = count;
  return decode_lpp(payload, at, n, out);
}

const char *uwb_tdoa3_strerror(int err) {
  switch (err) {
    case UWB_TDOA3_OK: return "ok";
    case UWB_TDOA3_ERR_ARG: return "argument";
    case UWB_TDOA3_ERR_MAC_HEADER: return "mac.header";
    case UWB_TDOA3_ERR_FRAME_LEN: return "mac.length";
    case UWB_TDOA3_ERR_TYPE: return "tdoa3.type";
    case UWB_TDOA3_ERR_HEADER: return "tdoa3.header";
    case UWB_TDOA3_ERR_REMOTES: return "tdoa3.remotes";
    case UWB_TDOA3_ERR_LPP_TYPE: return "tdoa3.lpp.type";
    case UWB_TDOA3_ERR_LPP_POSITION: return "tdoa3.lpp.position";
    default: return "unknown";
  }
}
