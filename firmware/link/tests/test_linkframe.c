/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Link frames, DUT side: the golden vectors of firmware/LINK_FRAMES.md §8 and the reassembler's
 * loss / reorder / orphan / malformed handling. */
#include <stdio.h>
#include <string.h>

#include "link_crc32.h"
#include "linkframe.h"
#include "link_test.h"

/* --- helpers --- */

static size_t unhex(const char *hex, uint8_t *out)
{
  size_t n = 0;
  unsigned v;
  while (sscanf(hex, " %2x", &v) == 1) {
    out[n++] = (uint8_t)v;
    hex += 2;
    while (*hex == ' ') {
      hex++;
    }
  }
  return n;
}

typedef struct {
  uint8_t pkt[64][LINK_MTU];
  size_t len[64];
  size_t n;
} capture_t;

static void capture(void *ctx, const uint8_t *pkt, size_t len)
{
  capture_t *c = ctx;
  memcpy(c->pkt[c->n], pkt, len);
  c->len[c->n] = len;
  c->n++;
}

static bool packet_is(const capture_t *c, size_t i, const char *hex)
{
  uint8_t want[LINK_MTU * 2];
  size_t n = unhex(hex, want);
  return i < c->n && c->len[i] == n && memcmp(c->pkt[i], want, n) == 0;
}

static link_rx_result_t feed_hex(link_rx_t *rx, const char *hex)
{
  uint8_t buf[64];
  size_t n = unhex(hex, buf);
  link_rx_result_t res;
  link_rx_feed(rx, buf, n, &res);
  return res;
}

static const char *V_HELLO = "01 00 02 30 00 01";
static const char *V_ADVANCE = "02 05 40 42 0f 00 00 00 00 00";
static const char *V_P2P_FRAME = "0000000000000000000000000017cf000000000000f1f10000803f0000004000004040";
static const char *V_P2P_RX = "12 07 0f 89 67 45 23 01 e8 03 00 17 f1 f1 00 00 80 3f 00 00 00 40 00 00 40 40";
static const char *V_TDOA_1 = "13 c8 29 ff ff ff ff ff 00 00 00 03 09 44 33 22 11 03 00 85 dd cc bb aa 23 81 01 06 04 03";
static const char *V_TDOA_2 = "7f c9 02 01 02 87 08 07 06 05 00 81 00 00 c0 3f 00 00 00 c0 00 00 80 3e";
/* the same frame without its position: form 1 */
static const char *V_TDOA_NOPOS_1 = "11 c8 1e ff ff ff ff ff 00 00 00 03 30 09 44 33 22 11 03 00 85 dd cc bb aa 23 81 01 06 04";
static const char *V_TDOA_NOPOS_2 = "7f c9 03 02 01 02 87 08 07 06 05 00 81";
static const char *V_TDOA_FRAME =
  "41dc000000ff0000000000cfbc030000000000cfbc"
  "3009443322110300" "85ddccbbaa238101" "0604030201028708" "07060500" "81f0010000c03f000000c00000803e";

/* §8 vectors 10 and 11 (version 3): vector 4's frame is anchor 3's reference; its next frame as one
 * UWB_RX_DELTA packet, and the one after (position moved) as two. */
static const char *V_DELTA = "14 ca 1a 03 1f 00 b4 c4 04 00 00 b4 c4 04 12 00 b0 c4 04 10 00 b8 c4 04 1e 00 a0 c4 04";
static const char *V_DELTA_FRAME =
  "41dc000000ff0000000000cfbc030000000000cfbc300a44e7e615030086dd7c80af2581010704bbc605028808a7ca09fe80"
  "f0010000c03f000000c00000803e";
static const char *V_MOVED_1 =
  "14 cb 26 03 1e 00 b4 c4 04 00 00 b4 c4 04 10 00 b0 c4 04 10 00 b8 c4 04 10 00 a0 c4 04 00";
static const char *V_MOVED_2 = "7f cc 00 00 40 00 00 00 c0 00 00 80 3e";
static const char *V_MOVED_FRAME =
  "41dc000000ff0000000000cfbc030000000000cfbc300b449bab1a030087dd2c45b42581010804738b0a028908478f0efe80"
  "f00100000040000000c00000803e";

static void test_golden_compact(void)
{
  link_rx_t rx;
  uint8_t want[LINK_FRAME_MAX];
  size_t want_len;
  link_rx_init(&rx);
  link_rx_result_t r = feed_hex(&rx, "01 c7 02 40 00 00"); /* HELLO, caps COMPACT */
  CHECK(r.has_msg && r.nerr == 0 && r.msg.caps == LINK_CAP_COMPACT);
  r = feed_hex(&rx, V_DELTA); /* no reference yet: refused, never rebuilt */
  CHECK(!r.has_msg && r.nerr == 2 && r.err[0].code == LINK_E_SEQ_GAP && r.err[1].code == LINK_E_NO_REF);

  r = feed_hex(&rx, "01 c7 02 40 00 00");
  r = feed_hex(&rx, V_TDOA_1);
  r = feed_hex(&rx, V_TDOA_2);
  CHECK(r.has_msg && r.nerr == 0);
  r = feed_hex(&rx, V_DELTA);
  want_len = unhex(V_DELTA_FRAME, want);
  CHECK(r.has_msg && r.nerr == 0 && r.msg.kind == LINK_MSG_UWB && r.msg.type == LINK_T_UWB_RX_DELTA);
  CHECK_EQ(r.msg.rx_ticks, 0x04C4B3FFull);
  CHECK_EQ(r.msg.dt_us, 0);
  CHECK(r.msg.len == want_len && memcmp(r.msg.data, want, want_len) == 0);
  r = feed_hex(&rx, V_MOVED_1);
  CHECK(!r.has_msg && r.nerr == 0);
  r = feed_hex(&rx, V_MOVED_2);
  want_len = unhex(V_MOVED_FRAME, want);
  CHECK(r.has_msg && r.nerr == 0 && r.msg.rx_ticks == 0x098967FFull);
  CHECK(r.msg.len == want_len && memcmp(r.msg.data, want, want_len) == 0);

  /* Any error drops every reference: the same delta is refused after a stale packet. */
  r = feed_hex(&rx, "02 c0 40 42 0f 00 00 00 00 00");
  CHECK(r.nerr == 1 && r.err[0].code == LINK_E_SEQ_STALE);
  r = feed_hex(&rx, "14 cd 1a 03 1f 00 b4 c4 04 00 00 b4 c4 04 12 00 b0 c4 04 10 00 b8 c4 04 1e 00 a0 c4 04");
  CHECK(!r.has_msg && r.nerr == 1 && r.err[0].code == LINK_E_NO_REF);
  /* A body shorter than its fields, with a reference: MALFORMED. */
  r = feed_hex(&rx, "01 c7 02 40 00 00");
  r = feed_hex(&rx, V_TDOA_1);
  r = feed_hex(&rx, V_TDOA_2);
  r = feed_hex(&rx, "14 ca 0b 03 1f 00 b4 c4 04 00 00 b4 c4 04");
  CHECK(!r.has_msg && r.nerr == 1 && r.err[0].code == LINK_E_MALFORMED);
}

static void test_golden_downstream(void)
{
  link_rx_t rx;
  link_rx_init(&rx);
  link_rx_result_t r = feed_hex(&rx, V_HELLO);
  CHECK(r.has_msg && r.nerr == 0 && r.msg.kind == LINK_MSG_HELLO);
  CHECK_EQ(r.msg.version, 2);
  CHECK_EQ(r.msg.caps, 0x30);
  CHECK_EQ(r.msg.flags, LINK_HELLO_FLAG_LOCKSTEP);

  link_rx_init(&rx);
  r = feed_hex(&rx, V_ADVANCE);
  CHECK(r.has_msg && r.nerr == 0 && r.msg.kind == LINK_MSG_ADVANCE);
  CHECK_EQ(r.msg.t_us, 1000000);

  uint8_t want[LINK_FRAME_MAX];
  size_t want_len = unhex(V_P2P_FRAME, want);
  CHECK_EQ(want_len, 35);
  link_rx_init(&rx);
  r = feed_hex(&rx, V_P2P_RX);
  CHECK(r.has_msg && r.nerr == 0 && r.msg.kind == LINK_MSG_UWB);
  CHECK_EQ(r.msg.rx_ticks, 0x0123456789ull);
  CHECK_EQ(r.msg.dt_us, 1000);
  CHECK(r.msg.len == want_len && memcmp(r.msg.data, want, want_len) == 0);

  want_len = unhex(V_TDOA_FRAME, want);
  CHECK_EQ(want_len, 64);
  link_rx_init(&rx);
  r = feed_hex(&rx, V_TDOA_1);
  CHECK(!r.has_msg && r.nerr == 0);
  r = feed_hex(&rx, V_TDOA_2);
  CHECK(r.has_msg && r.nerr == 0 && r.msg.kind == LINK_MSG_UWB);
  CHECK_EQ(r.msg.rx_ticks, 0xFFFFFFFFFFull);
  CHECK_EQ(r.msg.dt_us, 0);
  CHECK(r.msg.len == want_len && memcmp(r.msg.data, want, want_len) == 0);
  CHECK_EQ(link_frame_form(want, want_len), LINK_FORM_TDOA3);

  want_len -= 14; /* without the position */
  link_rx_init(&rx);
  r = feed_hex(&rx, V_TDOA_NOPOS_1);
  CHECK(!r.has_msg && r.nerr == 0);
  r = feed_hex(&rx, V_TDOA_NOPOS_2);
  CHECK(r.has_msg && r.nerr == 0 && r.msg.kind == LINK_MSG_UWB);
  CHECK(r.msg.len == want_len && memcmp(r.msg.data, want, want_len) == 0);
  CHECK_EQ(link_frame_form(want, want_len), LINK_FORM_ANCHOR);
}

/* Every form rebuilds the frame it was made of, byte for byte, at the edges of form 3's test. */
static void test_form_round_trips(void)
{
  uint8_t frame[LINK_FRAME_MAX];
  size_t n = unhex(V_TDOA_FRAME, frame);
  uint8_t shortest[36];
  memcpy(shortest, frame, 22);              /* anchor header + 0x30 */
  memcpy(shortest + 22, frame + n - 14, 14); /* F0 01 x y z */
  const struct {
    const uint8_t *f;
    size_t len;
    uint8_t form;
  } cases[] = {
    {frame, n, LINK_FORM_TDOA3},
    {frame, n - 14, LINK_FORM_ANCHOR},
    {shortest, sizeof(shortest), LINK_FORM_TDOA3},
    {shortest, sizeof(shortest) - 1, LINK_FORM_ANCHOR},
  };
  for (size_t k = 0; k < sizeof(cases) / sizeof(cases[0]); k++) {
    CHECK_EQ(link_frame_form(cases[k].f, cases[k].len), cases[k].form);
    capture_t c = {0};
    link_tx_t tx;
    link_tx_init(&tx, capture, &c);
    link_tx_uwb(&tx, cases[k].f, cases[k].len, 7, 9);
    CHECK(c.n >= 1 && c.pkt[0][0] == LINK_T_UWB_TX + cases[k].form);
    uint8_t body[LINK_FRAME_MAX];
    size_t got = c.len[0] - 13u;
    memcpy(body, &c.pkt[0][13], got);
    for (size_t i = 1; i < c.n; i++) {
      memcpy(body + got, &c.pkt[i][2], c.len[i] - 2u);
      got += c.len[i] - 2u;
    }
    CHECK_EQ(got, c.pkt[0][2]);
    uint8_t back[LINK_FRAME_MAX];
    size_t len = link_frame_rebuild(cases[k].form, body, got, back);
    CHECK(len == cases[k].len && memcmp(back, cases[k].f, len) == 0);
  }
  uint8_t twelve[12] = {0};
  uint8_t out[LINK_FRAME_MAX];
  CHECK_EQ(link_frame_rebuild(LINK_FORM_TDOA3, twelve, sizeof(twelve), out), 0); /* body 12 < 13 */
}

static void test_golden_upstream(void)
{
  capture_t c = {0};
  link_tx_t tx;
  link_tx_init(&tx, capture, &c);
  link_tx_hello_ack(&tx, 0x3F, LINK_HELLO_FLAG_LOCKSTEP, 0x26, 123456);
  CHECK(packet_is(&c, 0, "81 00 02 3f 00 01 26 40 e2 01 00 00 00 00 00"));

  uint8_t p2p[LINK_FRAME_MAX];
  size_t n = unhex("00000000000000000000000000" "26cf000000000000" "f1f1" "000000000000000000000000", p2p);
  CHECK_EQ(n, 35);
  tx.seq = 1;
  link_tx_uwb(&tx, p2p, n, 0x10, 2500);
  CHECK(packet_is(&c, 1, "92 01 0f 10 00 00 00 00 c4 09 00 00 00 26 f1 f1 00 00 00 00 00 00 00 00 00 00 00 00"));

  link_err_t e = {LINK_E_SEQ_GAP, LINK_T_CONT, 3, 5};
  link_tx_error(&tx, &e);
  CHECK(packet_is(&c, 2, "84 02 01 7f 03 05 01 00"));

  tx.seq = 4;
  link_ack_t a = {1000000, 3, 0xDEADBEEFu, 1, 0, 2, 7};
  link_tx_ack(&tx, &a);
  CHECK(packet_is(&c, 3, "82 04 40 42 0f 00 00 00 00 00 03 00 00 00 ef be ad de 01 00 00 00 02 00 00 00 07 00 00 00"));

  link_setpoint_t sp = {7, 999500, LINK_SP_VELOCITY, 1, LINK_SP_FLAG_Z_HOLD, {0.5f, -0.25f, 0.0f}, 1.5f};
  link_tx_setpoint(&tx, &sp);
  CHECK(packet_is(&c, 4, "85 05 07 00 00 00 4c 40 0f 00 00 02 01 01 00 00 00 3f 00 00 80 be 00 00 00 00 00 00 c0 3f"));
}

/* A long raw frame goes out as start + CONTs and comes back through a DUT-direction parser of
 * the same layout (the upstream start header is 2 bytes longer, so count bytes explicitly). */
static void test_upstream_fragmentation(void)
{
  capture_t c = {0};
  link_tx_t tx;
  link_tx_init(&tx, capture, &c);
  uint8_t frame[LINK_FRAME_MAX];
  for (size_t i = 0; i < sizeof(frame); i++) {
    frame[i] = (uint8_t)(i * 7u + 1u); /* not a template header: raw form */
  }
  link_tx_uwb(&tx, frame, sizeof(frame), 1, 2);
  /* 125 body bytes: 17 in the start packet, then 28 + 28 + 28 + 24 */
  CHECK_EQ(c.n, 5);
  CHECK_EQ(c.pkt[0][0], LINK_T_UWB_TX + LINK_FORM_RAW);
  CHECK_EQ(c.len[0], 30);
  CHECK_EQ(c.len[4], 2 + 24);
  uint8_t back[LINK_FRAME_MAX];
  size_t off = 0;
  memcpy(back, &c.pkt[0][13], 17);
  off = 17;
  for (size_t i = 1; i < c.n; i++) {
    CHECK_EQ(c.pkt[i][0], LINK_T_CONT);
    CHECK_EQ(c.pkt[i][1], i);
    memcpy(back + off, &c.pkt[i][2], c.len[i] - 2);
    off += c.len[i] - 2;
  }
  CHECK(off == sizeof(frame) && memcmp(back, frame, off) == 0);
  /* frames the DUT cannot have sent are not mirrored */
  size_t before = c.n;
  link_tx_uwb(&tx, frame, LINK_MAC_HEADER_LEN, 1, 2);
  CHECK_EQ(c.n, before);
}

/* Splits a raw frame into downstream packets the way the spec fragments them. */
static size_t fragment_raw(const uint8_t *frame, size_t len, uint8_t seq0, uint8_t pkts[][LINK_MTU], size_t *lens)
{
  size_t n = 0, first = len < 19 ? len : 19;
  pkts[0][0] = LINK_T_UWB_RX;
  pkts[0][1] = seq0;
  pkts[0][2] = (uint8_t)len;
  memset(&pkts[0][3], 0x5A, 8); /* rx_ticks and dt */
  memcpy(&pkts[0][11], frame, first);
  lens[n++] = 11 + first;
  for (size_t off = first; off < len; off += 28) {
    size_t k = len - off < 28 ? len - off : 28;
    pkts[n][0] = LINK_T_CONT;
    pkts[n][1] = (uint8_t)(seq0 + n);
    memcpy(&pkts[n][2], frame + off, k);
    lens[n++] = 2 + k;
  }
  return n;
}

static void test_reassembly_faults(void)
{
  uint8_t frame[100];
  for (size_t i = 0; i < sizeof(frame); i++) {
    frame[i] = (uint8_t)(0xA0u ^ i);
  }
  uint8_t pkts[8][LINK_MTU];
  size_t lens[8];
  size_t n = fragment_raw(frame, sizeof(frame), 10, pkts, lens);
  CHECK_EQ(n, 4); /* 19 + 28 + 28 + 25 */
  link_rx_t rx;
  link_rx_result_t r;

  /* in order: one message, byte exact */
  link_rx_init(&rx);
  for (size_t i = 0; i < n; i++) {
    link_rx_feed(&rx, pkts[i], lens[i], &r);
    CHECK_EQ(r.nerr, 0);
    CHECK(r.has_msg == (i == n - 1));
  }
  CHECK(r.msg.len == sizeof(frame) && memcmp(r.msg.data, frame, sizeof(frame)) == 0);

  /* a lost fragment: SEQ_GAP, then the rest of the message is orphaned; nothing assembled */
  link_rx_init(&rx);
  link_rx_feed(&rx, pkts[0], lens[0], &r);
  link_rx_feed(&rx, pkts[2], lens[2], &r);
  CHECK(!r.has_msg);
  CHECK_EQ(r.nerr, 2);
  CHECK_EQ(r.err[0].code, LINK_E_SEQ_GAP);
  CHECK_EQ(r.err[0].expected, 11);
  CHECK_EQ(r.err[0].rx_seq, 12);
  CHECK_EQ(r.err[1].code, LINK_E_ORPHAN_CONT);
  link_rx_feed(&rx, pkts[3], lens[3], &r);
  CHECK(!r.has_msg && r.nerr == 1 && r.err[0].code == LINK_E_ORPHAN_CONT);

  /* swapped fragments: gap, then the late one is stale; nothing assembled */
  link_rx_init(&rx);
  link_rx_feed(&rx, pkts[0], lens[0], &r);
  link_rx_feed(&rx, pkts[2], lens[2], &r);
  link_rx_feed(&rx, pkts[1], lens[1], &r);
  CHECK(!r.has_msg && r.nerr == 1 && r.err[0].code == LINK_E_SEQ_STALE);
  CHECK_EQ(r.err[0].expected, 13);
  link_rx_feed(&rx, pkts[3], lens[3], &r);
  CHECK(!r.has_msg && r.nerr == 1 && r.err[0].code == LINK_E_ORPHAN_CONT);

  /* a duplicated fragment is stale and does not disturb the message */
  link_rx_init(&rx);
  link_rx_feed(&rx, pkts[0], lens[0], &r);
  link_rx_feed(&rx, pkts[1], lens[1], &r);
  link_rx_feed(&rx, pkts[1], lens[1], &r);
  CHECK(r.nerr == 1 && r.err[0].code == LINK_E_SEQ_STALE);
  link_rx_feed(&rx, pkts[2], lens[2], &r);
  link_rx_feed(&rx, pkts[3], lens[3], &r);
  CHECK(r.has_msg && r.nerr == 0 && memcmp(r.msg.data, frame, sizeof(frame)) == 0);

  /* a new message before the last fragment: INTERRUPTED, the new one still assembles */
  link_rx_init(&rx);
  for (size_t i = 0; i < 3; i++) {
    link_rx_feed(&rx, pkts[i], lens[i], &r);
  }
  uint8_t adv[10] = {LINK_T_ADVANCE, 13, 1, 0, 0, 0, 0, 0, 0, 0};
  link_rx_feed(&rx, adv, sizeof(adv), &r);
  CHECK(r.has_msg && r.msg.kind == LINK_MSG_ADVANCE && r.nerr == 1 && r.err[0].code == LINK_E_INTERRUPTED);
  CHECK_EQ(r.msg.t_us, 1);

  /* a CONT of the wrong length drops the message */
  link_rx_init(&rx);
  link_rx_feed(&rx, pkts[0], lens[0], &r);
  link_rx_feed(&rx, pkts[1], lens[1] - 1, &r);
  CHECK(!r.has_msg && r.nerr == 1 && r.err[0].code == LINK_E_MALFORMED);
  link_rx_feed(&rx, pkts[2], lens[2], &r);
  CHECK(r.nerr == 1 && r.err[0].code == LINK_E_ORPHAN_CONT);

  /* a HELLO resynchronises whatever the sequence */
  link_rx_init(&rx);
  link_rx_feed(&rx, pkts[0], lens[0], &r);
  r = feed_hex(&rx, "01 99 01 00 00 00");
  CHECK(r.has_msg && r.msg.kind == LINK_MSG_HELLO && r.nerr == 0);
  CHECK_EQ(rx.expected, 0x9A);
  link_rx_feed(&rx, pkts[1], lens[1], &r); /* its message was dropped by the HELLO */
  CHECK(r.nerr == 2 && r.err[0].code == LINK_E_SEQ_GAP && r.err[1].code == LINK_E_ORPHAN_CONT);

  /* sequence wraps from 255 to 0 */
  link_rx_init(&rx);
  n = fragment_raw(frame, sizeof(frame), 254, pkts, lens);
  for (size_t i = 0; i < n; i++) {
    link_rx_feed(&rx, pkts[i], lens[i], &r);
    CHECK_EQ(r.nerr, 0);
  }
  CHECK(r.has_msg && memcmp(r.msg.data, frame, sizeof(frame)) == 0);
}

static void test_malformed(void)
{
  link_rx_t rx;
  link_rx_result_t r;
  link_rx_init(&rx);
  uint8_t one = LINK_T_ADVANCE;
  link_rx_feed(&rx, &one, 1, &r);
  CHECK(r.nerr == 1 && r.err[0].code == LINK_E_MALFORMED && !r.has_msg);
  r = feed_hex(&rx, "02 00 01 02 03");              /* short ADVANCE */
  CHECK(r.nerr == 1 && r.err[0].code == LINK_E_MALFORMED);
  r = feed_hex(&rx, "55 01 00");                    /* unknown type */
  CHECK(r.nerr == 1 && r.err[0].code == LINK_E_UNKNOWN_TYPE);
  r = feed_hex(&rx, "82 02 00");                    /* an upstream type downstream */
  CHECK(r.nerr == 1 && r.err[0].code == LINK_E_UNKNOWN_TYPE);
  r = feed_hex(&rx, "01 03 01 00");                 /* HELLO of the wrong length */
  CHECK(r.nerr == 1 && r.err[0].code == LINK_E_MALFORMED);
  r = feed_hex(&rx, "10 04 15 00 00 00 00 00 00 00 00"); /* raw body 21 < 22 */
  CHECK(r.nerr == 1 && r.err[0].code == LINK_E_MALFORMED);
  r = feed_hex(&rx, "11 05 01 00 00 00 00 00 00 00 00 07"); /* elided body 1 < 2 */
  CHECK(r.nerr == 1 && r.err[0].code == LINK_E_MALFORMED);
  r = feed_hex(&rx, "11 06 6a 00 00 00 00 00 00 00 00"); /* elided body 106 > 105 */
  CHECK(r.nerr == 1 && r.err[0].code == LINK_E_MALFORMED);
  r = feed_hex(&rx, "13 07 0c 00 00 00 00 00 00 00 00"); /* form 3 body 12 < 13 */
  CHECK(r.nerr == 1 && r.err[0].code == LINK_E_MALFORMED);
  r = feed_hex(&rx, "20 08 00 00");                 /* empty table */
  CHECK(r.nerr == 1 && r.err[0].code == LINK_E_MALFORMED);
  r = feed_hex(&rx, "20 09 01 10");                 /* table longer than 4096 */
  CHECK(r.nerr == 1 && r.err[0].code == LINK_E_MALFORMED);
  r = feed_hex(&rx, "12 0a 03 00 00 00 00 00 00 00 00 17 f1"); /* start shorter than body and MTU */
  CHECK(r.nerr == 1 && r.err[0].code == LINK_E_MALFORMED);
  uint8_t big[LINK_MTU + 1] = {LINK_T_CONT, 0x0b};
  link_rx_feed(&rx, big, sizeof(big), &r);
  CHECK(r.nerr == 1 && r.err[0].code == LINK_E_MALFORMED);
  /* every truncation of a valid two-packet message's first packet is refused */
  uint8_t p[LINK_MTU];
  size_t n = unhex(V_TDOA_1, p);
  for (size_t len = 2; len < n; len++) {
    link_rx_init(&rx);
    link_rx_feed(&rx, p, len, &r);
    CHECK(r.nerr == 1 && r.err[0].code == LINK_E_MALFORMED && !r.has_msg);
  }
}

static void test_table_reassembly(void)
{
  static uint8_t blob[LINK_TABLE_MAX];
  for (size_t i = 0; i < sizeof(blob); i++) {
    blob[i] = (uint8_t)(i ^ (i >> 8));
  }
  link_rx_t rx;
  link_rx_result_t r;
  link_rx_init(&rx);
  uint8_t p[LINK_MTU] = {LINK_T_TABLE, 0, 0x00, 0x10};
  memcpy(&p[4], blob, 26);
  link_rx_feed(&rx, p, 30, &r);
  CHECK(!r.has_msg && r.nerr == 0);
  uint8_t seq = 1;
  size_t off = 26, packets = 1;
  while (off < sizeof(blob)) {
    size_t k = sizeof(blob) - off < 28 ? sizeof(blob) - off : 28;
    p[0] = LINK_T_CONT;
    p[1] = seq++;
    memcpy(&p[2], blob + off, k);
    link_rx_feed(&rx, p, 2 + k, &r);
    CHECK_EQ(r.nerr, 0);
    off += k;
    packets++;
  }
  CHECK_EQ(packets, 147); /* 26 + 145 x 28 + 10 */
  CHECK(r.has_msg && r.msg.kind == LINK_MSG_TABLE && r.msg.len == sizeof(blob));
  CHECK(memcmp(r.msg.data, blob, sizeof(blob)) == 0);
}

/* §8 vector 12: PLANT_STATE in two packets, decoded to the fixed-point values; a wrong body length
 * is MALFORMED; a CONT missing after the start is an INTERRUPTED message, never a state. */
static void test_golden_plant_state(void)
{
  static link_rx_t rx;
  link_rx_init(&rx);
  link_rx_result_t r = feed_hex(&rx, "04 09 26 c4 09 00 e2 04 00 3c f6 ff ee 02 00 f4 01 06 ff 00 00 64 00 ce ff 19 00 e0 7f 00");
  CHECK(!r.has_msg && r.nerr == 0);
  r = feed_hex(&rx, "7f 0a 00 95 05 00 00 0a 00 ec ff f4 01");
  CHECK(r.has_msg && r.nerr == 0 && r.msg.kind == LINK_MSG_PLANT_STATE && r.msg.type == LINK_T_PLANT_STATE);
  const link_msg_t *m = &r.msg;
  CHECK_EQ(m->dt_us, 2500);
  CHECK(m->pos[0] == 1250.0f * LINK_PLANT_POS_UNIT && m->pos[1] == -2500.0f * LINK_PLANT_POS_UNIT &&
        m->pos[2] == 750.0f * LINK_PLANT_POS_UNIT);
  CHECK(m->vel[0] == 500.0f * LINK_PLANT_VEL_UNIT && m->vel[1] == -250.0f * LINK_PLANT_VEL_UNIT && m->vel[2] == 0.0f);
  CHECK(m->acc[0] == 100.0f * LINK_PLANT_ACC_UNIT && m->acc[1] == -50.0f * LINK_PLANT_ACC_UNIT &&
        m->acc[2] == 25.0f * LINK_PLANT_ACC_UNIT);
  CHECK(m->q[0] == 32736.0f * LINK_PLANT_Q_UNIT && m->q[1] == 0.0f && m->q[2] == 1429.0f * LINK_PLANT_Q_UNIT &&
        m->q[3] == 0.0f);
  CHECK(m->omega[0] == 10.0f * LINK_PLANT_OMEGA_UNIT && m->omega[1] == -20.0f * LINK_PLANT_OMEGA_UNIT &&
        m->omega[2] == 500.0f * LINK_PLANT_OMEGA_UNIT);
  /* body_len 37: MALFORMED */
  r = feed_hex(&rx, "04 0b 25 c4 09 00 e2 04 00 3c f6 ff ee 02 00 f4 01 06 ff 00 00 64 00 ce ff 19 00 e0 7f 00");
  CHECK(!r.has_msg && r.nerr == 1 && r.err[0].code == LINK_E_MALFORMED);
  /* a start, then another message: INTERRUPTED, the state dropped */
  r = feed_hex(&rx, "04 0c 26 c4 09 00 e2 04 00 3c f6 ff ee 02 00 f4 01 06 ff 00 00 64 00 ce ff 19 00 e0 7f 00");
  CHECK(!r.has_msg && r.nerr == 0);
  r = feed_hex(&rx, "02 0d 40 42 0f 00 00 00 00 00");
  CHECK(r.has_msg && r.msg.kind == LINK_MSG_ADVANCE && r.nerr == 1 && r.err[0].code == LINK_E_INTERRUPTED);
  /* the most negative counts decode to the ends of the ranges */
  r = feed_hex(&rx, "04 0e 26 ff ff ff 00 00 80 00 00 80 00 00 80 00 80 00 80 00 80 00 80 00 80 00 80 00 80 00");
  r = feed_hex(&rx, "7f 0f 80 00 80 00 80 00 80 00 80 00 80");
  CHECK(r.has_msg && r.msg.kind == LINK_MSG_PLANT_STATE && r.msg.dt_us == 0xFFFFFFu);
  CHECK(r.msg.pos[0] == -8388608.0f * LINK_PLANT_POS_UNIT && r.msg.vel[0] == -32768.0f * LINK_PLANT_VEL_UNIT);
  CHECK(r.msg.q[3] == -32768.0f * LINK_PLANT_Q_UNIT && r.msg.omega[2] == -32768.0f * LINK_PLANT_OMEGA_UNIT);
}

static void test_crc32(void)
{
  const uint8_t check[] = "123456789";
  CHECK_EQ(link_crc32(0, check, 9), 0xCBF43926u);
  CHECK_EQ(link_crc32(link_crc32(0, check, 4), check + 4, 5), 0xCBF43926u);
  CHECK_EQ(link_crc32(0, check, 0), 0);
}

int main(void)
{
  test_crc32();
  test_golden_downstream();
  test_golden_compact();
  test_golden_upstream();
  test_upstream_fragmentation();
  test_reassembly_faults();
  test_malformed();
  test_form_round_trips();
  test_table_reassembly();
  test_golden_plant_state();
  return LINK_TEST_EXIT("test_linkframe");
}
