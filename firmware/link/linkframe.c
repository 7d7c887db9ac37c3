/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "linkframe.h"

#include <string.h>

#include "link_le.h"

#define UWB_RX_HEADER 11u   /* type, seq, body_len, rx_ticks u40, dt_us u24 */
#define UWB_TX_HEADER 13u   /* type, seq, body_len, tx_ticks u40, t_us u40 */
#define TABLE_HEADER 4u     /* type, seq, total_len u16 */
#define PLANT_HEADER 3u     /* type, seq, body_len */
#define ELIDED_BODY_MAX (LINK_FRAME_MAX - LINK_MAC_HEADER_LEN + 1u)

enum { LEN_HELLO = 6, LEN_ADVANCE = 10, LEN_IDEAL_POS = 29 };

static const uint8_t anchor_template[LINK_MAC_HEADER_LEN] = {
  0x41, 0xDC, 0x00, 0x00, 0x00, 0xFF, 0x00, 0x00, 0x00, 0x00, 0x00,
  0xCF, 0xBC, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xCF, 0xBC};
static const uint8_t p2p_template[LINK_MAC_HEADER_LEN] = {
  0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
  0x00, 0x00, 0x00, 0xCF, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
#define SOURCE_ID_OFFSET 13u
#define TDOA3_TYPE 0x30u     /* first MAC payload byte of a TDoA3 anchor packet */
#define POSITION_TAIL 12u    /* the three float32 after the LPP header F0 01 */
#define TDOA3_ELIDED 3u      /* form 3 leaves out the type byte and F0 01 */

static float get_f32(const uint8_t *p)
{
  uint32_t u = (uint32_t)link_le_get(p, 4);
  float f;
  memcpy(&f, &u, 4);
  return f;
}

static void put_f32(uint8_t *p, float f)
{
  uint32_t u;
  memcpy(&u, &f, 4);
  link_le_put(p, u, 4);
}

static bool header_matches(const uint8_t *frame, const uint8_t *tmpl)
{
  for (unsigned k = 0; k < LINK_MAC_HEADER_LEN; k++) {
    if (k != SOURCE_ID_OFFSET && frame[k] != tmpl[k]) {
      return false;
    }
  }
  return true;
}

/* The MAC payload starts with the TDoA3 type and ends with the 14-byte LPP position F0 01 x y z. */
static bool is_tdoa3_with_position(const uint8_t *frame, size_t len)
{
  return len >= LINK_MAC_HEADER_LEN + TDOA3_ELIDED + POSITION_TAIL && frame[LINK_MAC_HEADER_LEN] == TDOA3_TYPE &&
         frame[len - POSITION_TAIL - 2u] == 0xF0u && frame[len - POSITION_TAIL - 1u] == 0x01u;
}

uint8_t link_frame_form(const uint8_t *frame, size_t len)
{
  if (len <= LINK_MAC_HEADER_LEN) {
    return LINK_FORM_RAW;
  }
  if (header_matches(frame, anchor_template)) {
    return is_tdoa3_with_position(frame, len) ? LINK_FORM_TDOA3 : LINK_FORM_ANCHOR;
  }
  if (header_matches(frame, p2p_template)) {
    return LINK_FORM_P2P;
  }
  return LINK_FORM_RAW;
}

static bool body_len_ok(uint8_t form, size_t body_len)
{
  if (form == LINK_FORM_RAW) {
    return body_len >= LINK_MAC_HEADER_LEN + 1u && body_len <= LINK_FRAME_MAX;
  }
  if (form == LINK_FORM_TDOA3) {
    return body_len >= 1u + POSITION_TAIL && body_len <= ELIDED_BODY_MAX - TDOA3_ELIDED;
  }
  return (form == LINK_FORM_ANCHOR || form == LINK_FORM_P2P) && body_len >= 2u &&
         body_len <= ELIDED_BODY_MAX;
}

size_t link_frame_rebuild(uint8_t form, const uint8_t *body, size_t body_len, uint8_t *out)
{
  if (!body_len_ok(form, body_len)) {
    return 0;
  }
  if (form == LINK_FORM_RAW) {
    memcpy(out, body, body_len);
    return body_len;
  }
  memcpy(out, form == LINK_FORM_P2P ? p2p_template : anchor_template, LINK_MAC_HEADER_LEN);
  out[SOURCE_ID_OFFSET] = body[0];
  if (form == LINK_FORM_TDOA3) {
    size_t range = body_len - 1u - POSITION_TAIL;
    uint8_t *p = out + LINK_MAC_HEADER_LEN;
    p[0] = TDOA3_TYPE;
    memcpy(p + 1, body + 1, range);
    p[1 + range] = 0xF0u;
    p[2 + range] = 0x01u;
    memcpy(p + 3 + range, body + 1 + range, POSITION_TAIL);
    return LINK_MAC_HEADER_LEN + body_len + TDOA3_ELIDED - 1u;
  }
  memcpy(out + LINK_MAC_HEADER_LEN, body + 1, body_len - 1u);
  return LINK_MAC_HEADER_LEN + body_len - 1u;
}

/* The message body of a frame of the given form (the inverse of link_frame_rebuild); its length. */
static size_t elide(uint8_t form, const uint8_t *frame, size_t len, uint8_t *body)
{
  if (form == LINK_FORM_RAW) {
    memcpy(body, frame, len);
    return len;
  }
  body[0] = frame[SOURCE_ID_OFFSET];
  if (form == LINK_FORM_TDOA3) {
    size_t range = len - LINK_MAC_HEADER_LEN - TDOA3_ELIDED - POSITION_TAIL;
    memcpy(body + 1, frame + LINK_MAC_HEADER_LEN + 1u, range);
    memcpy(body + 1 + range, frame + len - POSITION_TAIL, POSITION_TAIL);
    return 1u + range + POSITION_TAIL;
  }
  memcpy(body + 1, frame + LINK_MAC_HEADER_LEN, len - LINK_MAC_HEADER_LEN);
  return len - LINK_MAC_HEADER_LEN + 1u;
}

/* --- version 3: UWB_RX_DELTA against the slot's reference (§3.2) --- */

#define DELTA_HEADER 3u     /* type, seq, body_len */
#define DELTA_BODY_MIN 11u
#define TDOA3_HEADER 7u     /* type, seq, tx u32, count */
#define POSITION_LEN 14u    /* F0 01 x y z */
#define CTL_POSITION 0x01u
#define CTL_RX_DELTA 0x02u
#define CTL_IDS 0x04u
#define CTL_SHORT 0x08u

typedef struct {
  uint8_t id, seq, n;
  uint32_t tx;
  uint8_t eid[LINK_DELTA_ENTRIES_MAX], esf[LINK_DELTA_ENTRIES_MAX];
  uint32_t erx[LINK_DELTA_ENTRIES_MAX];
  uint16_t etof[LINK_DELTA_ENTRIES_MAX];
  const uint8_t *position; /* the 12 bytes after F0 01 */
} tdoa3_t;

/* A frame that can be a reference: form 3, a 7-bit seq, at most 15 entries that walk exactly
 * to the position (the bench applies the same rule: hil/link/frames.py parse_ref). */
static bool parse_ref(const uint8_t *frame, size_t len, tdoa3_t *t)
{
  if (len > LINK_FRAME_MAX || link_frame_form(frame, len) != LINK_FORM_TDOA3) {
    return false;
  }
  const uint8_t *p = frame + LINK_MAC_HEADER_LEN;
  size_t end = len - LINK_MAC_HEADER_LEN - POSITION_LEN;
  if (end < TDOA3_HEADER || p[1] > 0x7Fu || p[6] > LINK_DELTA_ENTRIES_MAX) {
    return false;
  }
  t->id = frame[SOURCE_ID_OFFSET];
  t->seq = p[1];
  t->tx = (uint32_t)link_le_get(&p[2], 4);
  t->n = p[6];
  size_t off = TDOA3_HEADER;
  for (unsigned k = 0; k < t->n; k++) {
    size_t size = (off + 6u <= end && (p[off + 1] & 0x80u) != 0) ? 8u : 6u;
    if (off + size > end) {
      return false;
    }
    t->eid[k] = p[off];
    t->esf[k] = p[off + 1];
    t->erx[k] = (uint32_t)link_le_get(&p[off + 2], 4);
    t->etof[k] = size == 8u ? (uint16_t)link_le_get(&p[off + 6], 2) : 0u;
    off += size;
  }
  t->position = frame + len - POSITION_TAIL;
  return off == end;
}

static void keep_ref(link_rx_t *rx, const uint8_t *frame, size_t len, uint64_t rx_ticks)
{
  tdoa3_t t;
  if (parse_ref(frame, len, &t)) {
    link_ref_t *r = &rx->refs[t.id % LINK_REF_SLOTS];
    r->valid = true;
    r->len = (uint8_t)len;
    r->rx_ticks = rx_ticks;
    memcpy(r->frame, frame, len);
  }
}

typedef struct {
  const uint8_t *b;
  size_t n, off;
  bool ok;
} reader_t;

static uint64_t take(reader_t *r, size_t k)
{
  if (!r->ok || r->off + k > r->n) {
    r->ok = false;
    return 0;
  }
  uint64_t v = link_le_get(r->b + r->off, (unsigned)k);
  r->off += k;
  return v;
}

static uint32_t take_varint(reader_t *r)
{
  uint32_t v = 0;
  for (unsigned shift = 0; shift < 28u; shift += 7u) {
    uint8_t byte = (uint8_t)take(r, 1);
    v |= (uint32_t)(byte & 0x7Fu) << shift;
    if ((byte & 0x80u) == 0) {
      if (v >= (1u << 24)) {
        r->ok = false;
      }
      return v;
    }
  }
  r->ok = false;
  return 0;
}

/* Rebuilds the delta body in rx->body into rx->frame; 0 or the error code (NO_REF, MALFORMED). */
static uint8_t delta_rebuild(link_rx_t *rx, size_t *len, uint64_t *rx_ticks, uint32_t *dt_us)
{
  reader_t r = {rx->body, rx->total, 0, true};
  uint8_t id = (uint8_t)take(&r, 1), ctl = (uint8_t)take(&r, 1);
  const link_ref_t *slot = &rx->refs[id % LINK_REF_SLOTS];
  tdoa3_t ref;
  if (!slot->valid || !parse_ref(slot->frame, slot->len, &ref) || ref.id != id) {
    return LINK_E_NO_REF;
  }
  if ((ctl & CTL_SHORT) != 0 && (ctl & CTL_IDS) == 0) {
    return LINK_E_MALFORMED;
  }
  *rx_ticks = (ctl & CTL_RX_DELTA) != 0 ? (slot->rx_ticks + take(&r, 4)) & 0xFFFFFFFFFFull : take(&r, 5);
  *dt_us = take_varint(&r);
  uint32_t tx = (uint32_t)(ref.tx + (uint32_t)take(&r, 4));
  uint8_t ids[256];
  size_t n = ref.n;
  if ((ctl & CTL_IDS) != 0) {
    memcpy(ids, ref.eid, n);
  } else {
    n = (size_t)take(&r, 1);
    for (size_t k = 0; k < n && r.ok; k++) {
      ids[k] = (uint8_t)take(&r, 1);
    }
  }
  uint8_t *out = rx->frame;
  size_t o = LINK_MAC_HEADER_LEN;
  memcpy(out, anchor_template, LINK_MAC_HEADER_LEN);
  out[SOURCE_ID_OFFSET] = id;
  out[o++] = TDOA3_TYPE;
  out[o++] = (uint8_t)((ref.seq + (ctl >> 4)) & 0x7Fu);
  link_le_put(&out[o], tx, 4);
  o += 4;
  out[o++] = (uint8_t)n;
  for (size_t k = 0; k < n && r.ok; k++) {
    if (o + 6u + POSITION_LEN > LINK_FRAME_MAX) {
      return LINK_E_MALFORMED;
    }
    out[o] = ids[k];
    if ((ctl & CTL_SHORT) != 0) {
      uint8_t code = (uint8_t)take(&r, 1);
      if ((code & 0x80u) != 0) {
        return LINK_E_MALFORMED;
      }
      out[o + 1] = (uint8_t)((ref.esf[k] & 0x80u) | (((ref.esf[k] & 0x7Fu) + (code >> 4)) & 0x7Fu));
      link_le_put(&out[o + 2], ref.erx[k] + (uint32_t)take(&r, 4), 4);
      o += 6;
      if ((ref.esf[k] & 0x80u) != 0) {
        if (o + 2u + POSITION_LEN > LINK_FRAME_MAX) {
          return LINK_E_MALFORMED;
        }
        int dtof = (code & 0x08u) != 0 ? (int)(code & 0x0Fu) - 16 : (int)(code & 0x0Fu);
        link_le_put(&out[o], (uint16_t)(ref.etof[k] + dtof), 2);
        o += 2;
      }
      continue;
    }
    uint8_t sf = (uint8_t)take(&r, 1);
    uint32_t erx = (uint32_t)take(&r, 4);
    for (unsigned j = 0; j < ref.n; j++) {
      if (ref.eid[j] == ids[k]) {
        erx += ref.erx[j];
        break;
      }
    }
    out[o + 1] = sf;
    link_le_put(&out[o + 2], erx, 4);
    o += 6;
    if ((sf & 0x80u) != 0) {
      if (o + 2u + POSITION_LEN > LINK_FRAME_MAX) {
        return LINK_E_MALFORMED;
      }
      link_le_put(&out[o], take(&r, 2), 2);
      o += 2;
    }
  }
  out[o++] = 0xF0u;
  out[o++] = 0x01u;
  if ((ctl & CTL_POSITION) != 0) {
    memcpy(&out[o], ref.position, POSITION_TAIL);
  } else if (r.ok && r.off + POSITION_TAIL <= r.n) {
    memcpy(&out[o], r.b + r.off, POSITION_TAIL);
    r.off += POSITION_TAIL;
  } else {
    r.ok = false;
  }
  if (!r.ok || r.off != r.n) {
    return LINK_E_MALFORMED;
  }
  *len = o + POSITION_TAIL;
  return 0;
}

/* --- receiving --- */

void link_rx_init(link_rx_t *rx)
{
  memset(rx, 0, sizeof(*rx));
}

static void add_err(link_rx_result_t *res, uint8_t code, uint8_t type, uint8_t expected, uint8_t seq)
{
  if (res->nerr < 2) {
    link_err_t *e = &res->err[res->nerr++];
    e->code = code;
    e->rx_type = type;
    e->expected = expected;
    e->rx_seq = seq;
  }
}

/* A two's-complement field of n bytes. */
static int32_t get_signed(const uint8_t *p, unsigned n)
{
  uint32_t v = (uint32_t)link_le_get(p, n);
  uint32_t sign = 1u << (8u * n - 1u);
  return (int32_t)(v ^ sign) - (int32_t)sign;
}

/* PLANT_STATE body (§4): dt_us u24, pos i24 x3, vel i16 x3, acc i16 x3, q i16 x4, omega i16 x3. */
static void decode_plant(const uint8_t *b, link_msg_t *m)
{
  m->kind = LINK_MSG_PLANT_STATE;
  m->dt_us = (uint32_t)link_le_get(b, 3);
  for (unsigned k = 0; k < 3; k++) {
    m->pos[k] = (float)get_signed(&b[3 + 3 * k], 3) * LINK_PLANT_POS_UNIT;
    m->vel[k] = (float)get_signed(&b[12 + 2 * k], 2) * LINK_PLANT_VEL_UNIT;
    m->acc[k] = (float)get_signed(&b[18 + 2 * k], 2) * LINK_PLANT_ACC_UNIT;
    m->omega[k] = (float)get_signed(&b[32 + 2 * k], 2) * LINK_PLANT_OMEGA_UNIT;
  }
  for (unsigned k = 0; k < 4; k++) {
    m->q[k] = (float)get_signed(&b[24 + 2 * k], 2) * LINK_PLANT_Q_UNIT;
  }
}

static bool is_uwb_start(uint8_t type)
{
  return type >= LINK_T_UWB_RX && type <= LINK_T_UWB_RX + LINK_FORM_TDOA3;
}

static void finish(link_rx_t *rx, uint8_t expected, uint8_t seq, link_rx_result_t *res)
{
  link_msg_t *m = &res->msg;
  uint8_t type = rx->type;
  memset(m, 0, sizeof(*m));
  m->type = type;
  m->seq = seq;
  rx->type = 0;
  if (type == LINK_T_TABLE) {
    m->kind = LINK_MSG_TABLE;
    m->data = rx->body;
    m->len = rx->total;
  } else if (type == LINK_T_PLANT_STATE) {
    decode_plant(rx->body, m);
  } else if (type == LINK_T_UWB_RX_DELTA) {
    uint8_t code = delta_rebuild(rx, &m->len, &m->rx_ticks, &m->dt_us);
    if (code != 0) {
      add_err(res, code, type, expected, seq);
      return;
    }
    m->kind = LINK_MSG_UWB;
    m->data = rx->frame;
    keep_ref(rx, rx->frame, m->len, m->rx_ticks);
  } else {
    m->kind = LINK_MSG_UWB;
    m->rx_ticks = rx->rx_ticks;
    m->dt_us = rx->dt_us;
    m->len = link_frame_rebuild((uint8_t)(type & 0x03u), rx->body, rx->total, rx->frame);
    m->data = rx->frame;
    keep_ref(rx, rx->frame, m->len, m->rx_ticks);
  }
  res->has_msg = true;
}

/* Starts a fragmented message; returns false (MALFORMED) on a bad length field. */
static bool start_message(link_rx_t *rx, const uint8_t *pkt, size_t len)
{
  uint8_t type = pkt[0];
  size_t header, total, cap;
  if (type == LINK_T_TABLE) {
    if (len < TABLE_HEADER) {
      return false;
    }
    header = TABLE_HEADER;
    total = (size_t)link_le_get(&pkt[2], 2);
    if (total == 0 || total > LINK_TABLE_MAX) {
      return false;
    }
  } else if (type == LINK_T_PLANT_STATE) {
    if (len < PLANT_HEADER) {
      return false;
    }
    header = PLANT_HEADER;
    total = pkt[2];
    if (total != LINK_PLANT_BODY) {
      return false;
    }
  } else if (type == LINK_T_UWB_RX_DELTA) {
    if (len < DELTA_HEADER) {
      return false;
    }
    header = DELTA_HEADER;
    total = pkt[2];
    if (total < DELTA_BODY_MIN) {
      return false;
    }
  } else {
    if (len < UWB_RX_HEADER) {
      return false;
    }
    header = UWB_RX_HEADER;
    total = pkt[2];
    if (!body_len_ok((uint8_t)(type & 0x03u), total)) {
      return false;
    }
    rx->rx_ticks = link_le_get(&pkt[3], 5);
    rx->dt_us = (uint32_t)link_le_get(&pkt[8], 3);
  }
  cap = LINK_MTU - header;
  if (len != header + (total < cap ? total : cap)) {
    return false;
  }
  rx->type = type;
  rx->total = (uint16_t)total;
  rx->got = (uint16_t)(len - header);
  memcpy(rx->body, pkt + header, rx->got);
  return true;
}

static void decode_single(uint8_t type, const uint8_t *pkt, link_rx_result_t *res)
{
  link_msg_t *m = &res->msg;
  memset(m, 0, sizeof(*m));
  m->type = type;
  m->seq = pkt[1];
  if (type == LINK_T_ADVANCE) {
    m->kind = LINK_MSG_ADVANCE;
    m->t_us = link_le_get(&pkt[2], 8);
  } else {
    m->kind = LINK_MSG_IDEAL_POS;
    m->dt_us = (uint32_t)link_le_get(&pkt[2], 3);
    for (unsigned k = 0; k < 3; k++) {
      m->pos[k] = get_f32(&pkt[5 + 4 * k]);
      m->vel[k] = get_f32(&pkt[17 + 4 * k]);
    }
  }
  res->has_msg = true;
}

static void feed(link_rx_t *rx, const uint8_t *pkt, size_t len, link_rx_result_t *res);

void link_rx_feed(link_rx_t *rx, const uint8_t *pkt, size_t len, link_rx_result_t *res)
{
  feed(rx, pkt, len, res);
  for (uint8_t k = 0; k < res->nerr; k++) {
    if (res->err[k].code != LINK_E_NO_REF) {
      memset(rx->refs, 0, sizeof(rx->refs)); /* what was lost may have been a reference */
    }
  }
}

static void feed(link_rx_t *rx, const uint8_t *pkt, size_t len, link_rx_result_t *res)
{
  res->nerr = 0;
  res->has_msg = false;
  if (len < 2 || len > LINK_MTU) {
    add_err(res, LINK_E_MALFORMED, len > 0 ? pkt[0] : 0, rx->expected, len > 1 ? pkt[1] : 0);
    return;
  }
  uint8_t type = pkt[0], seq = pkt[1];
  if (type == LINK_T_HELLO && len == LEN_HELLO) {
    rx->have_expected = true;
    rx->expected = (uint8_t)(seq + 1u);
    rx->type = 0;
    memset(rx->refs, 0, sizeof(rx->refs));
    memset(&res->msg, 0, sizeof(res->msg));
    res->msg.kind = LINK_MSG_HELLO;
    res->msg.type = type;
    res->msg.seq = seq;
    res->msg.version = pkt[2];
    res->msg.caps = (uint16_t)link_le_get(&pkt[3], 2);
    res->msg.flags = pkt[5];
    res->has_msg = true;
    return;
  }
  if (rx->have_expected && seq != rx->expected) {
    uint8_t d = (uint8_t)(seq - rx->expected);
    if (d >= 128u) {
      add_err(res, LINK_E_SEQ_STALE, type, rx->expected, seq);
      return;
    }
    add_err(res, LINK_E_SEQ_GAP, type, rx->expected, seq);
    rx->type = 0;
  }
  uint8_t expected = rx->expected;
  rx->have_expected = true;
  rx->expected = (uint8_t)(seq + 1u);

  if (type == LINK_T_CONT) {
    if (rx->type == 0) {
      add_err(res, LINK_E_ORPHAN_CONT, type, expected, seq);
      return;
    }
    size_t remaining = (size_t)(rx->total - rx->got);
    size_t n = remaining < LINK_CONT_DATA ? remaining : LINK_CONT_DATA;
    if (len != 2u + n) {
      add_err(res, LINK_E_MALFORMED, type, expected, seq);
      rx->type = 0;
      return;
    }
    memcpy(rx->body + rx->got, pkt + 2, n);
    rx->got = (uint16_t)(rx->got + n);
    if (rx->got == rx->total) {
      finish(rx, expected, seq, res);
    }
    return;
  }
  bool start = is_uwb_start(type) || type == LINK_T_TABLE || type == LINK_T_UWB_RX_DELTA ||
               type == LINK_T_PLANT_STATE;
  bool single = type == LINK_T_ADVANCE || type == LINK_T_IDEAL_POS;
  if (!start && !single) {
    add_err(res, type == LINK_T_HELLO ? LINK_E_MALFORMED : LINK_E_UNKNOWN_TYPE, type, expected, seq);
    return;
  }
  if (rx->type != 0) {
    add_err(res, LINK_E_INTERRUPTED, type, expected, seq);
    rx->type = 0;
  }
  if (single) {
    if (len != (type == LINK_T_ADVANCE ? LEN_ADVANCE : LEN_IDEAL_POS)) {
      add_err(res, LINK_E_MALFORMED, type, expected, seq);
      return;
    }
    decode_single(type, pkt, res);
    return;
  }
  if (!start_message(rx, pkt, len)) {
    add_err(res, LINK_E_MALFORMED, type, expected, seq);
    return;
  }
  if (rx->got == rx->total) {
    finish(rx, expected, seq, res);
  }
}

/* --- sending --- */

void link_tx_init(link_tx_t *tx, link_emit_fn emit, void *ctx)
{
  memset(tx, 0, sizeof(*tx));
  tx->emit = emit;
  tx->ctx = ctx;
}

void link_tx_restart(link_tx_t *tx)
{
  tx->seq = 0;
  tx->errors = 0;
}

static void emit(link_tx_t *tx, uint8_t *pkt, size_t len)
{
  pkt[1] = tx->seq++;
  tx->emit(tx->ctx, pkt, len);
}

void link_tx_hello_ack(link_tx_t *tx, uint16_t caps, uint8_t flags, uint8_t radio_id, uint64_t now_us)
{
  uint8_t p[15];
  p[0] = LINK_T_HELLO_ACK;
  p[2] = LINK_VERSION;
  link_le_put(&p[3], caps, 2);
  p[5] = flags;
  p[6] = radio_id;
  link_le_put(&p[7], now_us, 8);
  emit(tx, p, sizeof(p));
}

void link_tx_ack(link_tx_t *tx, const link_ack_t *a)
{
  uint8_t p[30];
  p[0] = LINK_T_ACK;
  link_le_put(&p[2], a->t_us, 8);
  link_le_put(&p[10], a->frames, 4);
  link_le_put(&p[14], a->frames_crc, 4);
  link_le_put(&p[18], a->errors, 2);
  link_le_put(&p[20], a->queued, 2);
  link_le_put(&p[22], a->tx_count, 4);
  link_le_put(&p[26], a->sp_seq, 4);
  emit(tx, p, sizeof(p));
}

void link_tx_table_result(link_tx_t *tx, int8_t status, uint16_t total_len)
{
  uint8_t p[5];
  p[0] = LINK_T_TABLE_RESULT;
  p[2] = (uint8_t)status;
  link_le_put(&p[3], total_len, 2);
  emit(tx, p, sizeof(p));
}

void link_tx_error(link_tx_t *tx, const link_err_t *e)
{
  uint8_t p[8];
  tx->errors++;
  p[0] = LINK_T_ERROR;
  p[2] = e->code;
  p[3] = e->rx_type;
  p[4] = e->expected;
  p[5] = e->rx_seq;
  link_le_put(&p[6], tx->errors, 2);
  emit(tx, p, sizeof(p));
}

void link_tx_setpoint(link_tx_t *tx, const link_setpoint_t *sp)
{
  uint8_t p[30];
  p[0] = LINK_T_SETPOINT;
  link_le_put(&p[2], sp->sp_seq, 4);
  link_le_put(&p[6], sp->t_us, 5);
  p[11] = sp->kind;
  p[12] = sp->status;
  p[13] = sp->flags;
  for (unsigned k = 0; k < 3; k++) {
    put_f32(&p[14 + 4 * k], sp->v[k]);
  }
  put_f32(&p[26], sp->z_hold);
  emit(tx, p, sizeof(p));
}

void link_tx_uwb(link_tx_t *tx, const uint8_t *frame, size_t len, uint64_t tx_ticks, uint64_t t_us)
{
  uint8_t p[LINK_MTU];
  if (len <= LINK_MAC_HEADER_LEN || len > LINK_FRAME_MAX) {
    return;
  }
  uint8_t form = link_frame_form(frame, len);
  uint8_t body[LINK_FRAME_MAX];
  size_t body_len = elide(form, frame, len, body);
  p[0] = (uint8_t)(LINK_T_UWB_TX + form);
  p[2] = (uint8_t)body_len;
  link_le_put(&p[3], tx_ticks, 5);
  link_le_put(&p[8], t_us, 5);
  size_t n = body_len < LINK_MTU - UWB_TX_HEADER ? body_len : LINK_MTU - UWB_TX_HEADER;
  memcpy(&p[UWB_TX_HEADER], body, n);
  emit(tx, p, UWB_TX_HEADER + n);
  for (size_t off = n; off < body_len; off += LINK_CONT_DATA) {
    size_t k = body_len - off < LINK_CONT_DATA ? body_len - off : LINK_CONT_DATA;
    p[0] = LINK_T_CONT;
    memcpy(&p[2], body + off, k);
    emit(tx, p, 2u + k);
  }
}
