/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The SITL in lockstep, end to end through sitl_handle: HELLO, formation-table upload, injected
 * P2P and ideal-position frames at their times, ADVANCE/ACK, the DUT's P2P TX mirrored at its TX
 * time, setpoints streamed, log samples in virtual time, and every link error path. The
 * formation comes from the core's own test encoder (firmware/core/tests/fc_test_tables.c). */
#include <string.h>

#include "link_crc32.h"
#include "link_le.h"
#include "fc_test_tables.h"
#include "sitl.h"
#include "link_test.h"
#include "sitl_vars.h"

#define CAP 4096

typedef struct {
  crtp_packet_t pk[CAP];
  size_t n;
} capture_t;

static void capture(void *ctx, const crtp_packet_t *pk)
{
  capture_t *c = ctx;
  if (c->n < CAP) {
    c->pk[c->n] = *pk;
  }
  c->n++;
}

static sitl_t s;
static capture_t cap;
static uint8_t down_seq;

static void send_app(const uint8_t *data, size_t n)
{
  crtp_packet_t pk;
  crtp_init(&pk, CRTP_PORT_PLATFORM, 2);
  memcpy(pk.data, data, n);
  pk.size = (uint8_t)n;
  sitl_handle(&s, &pk);
}

/* --- a minimal bench-side encoder (the byte layout is checked by the vectors of
 * firmware/link/tests/test_linkframe.c) --- */

static void send_hello(uint16_t caps, uint8_t flags, uint8_t version)
{
  uint8_t p[6] = {LINK_T_HELLO, down_seq++, version, 0, 0, flags};
  link_le_put(&p[3], caps, 2);
  send_app(p, sizeof(p));
}

static void send_advance(uint64_t t_us)
{
  uint8_t p[10] = {LINK_T_ADVANCE, down_seq++};
  link_le_put(&p[2], t_us, 8);
  send_app(p, sizeof(p));
}

static void send_ideal(uint32_t dt_us, float x, float y, float z)
{
  uint8_t p[29] = {LINK_T_IDEAL_POS, down_seq++};
  float v[6] = {x, y, z, 0, 0, 0};
  link_le_put(&p[2], dt_us, 3);
  memcpy(&p[5], v, sizeof(v));
  send_app(p, sizeof(p));
}

/* Sends body as a fragmented message; skip = index of a packet not to send (or -1). */
static void send_message(const uint8_t *header, size_t hlen, const uint8_t *body, size_t blen, int skip)
{
  uint8_t p[LINK_MTU];
  size_t first = blen < LINK_MTU - hlen ? blen : LINK_MTU - hlen;
  memcpy(p, header, hlen);
  p[1] = down_seq++;
  memcpy(&p[hlen], body, first);
  if (skip != 0) {
    send_app(p, hlen + first);
  }
  int i = 1;
  for (size_t off = first; off < blen; off += LINK_CONT_DATA, i++) {
    size_t k = blen - off < LINK_CONT_DATA ? blen - off : LINK_CONT_DATA;
    p[0] = LINK_T_CONT;
    p[1] = down_seq++;
    memcpy(&p[2], body + off, k);
    if (i != skip) {
      send_app(p, 2 + k);
    }
  }
}

static void send_frame(const uint8_t *frame, size_t len, uint64_t rx_ticks, uint32_t dt_us, int skip)
{
  uint8_t h[11] = {LINK_T_UWB_RX + LINK_FORM_RAW, 0, (uint8_t)len};
  link_le_put(&h[3], rx_ticks, 5);
  link_le_put(&h[8], dt_us, 3);
  send_message(h, sizeof(h), frame, len, skip);
}

static void send_table(const uint8_t *blob, size_t len)
{
  uint8_t h[4] = {LINK_T_TABLE, 0};
  link_le_put(&h[2], len, 2);
  send_message(h, sizeof(h), blob, len, -1);
}

/* --- reading what the SITL sent --- */

static const crtp_packet_t *find_app(size_t from, uint8_t type, size_t *at)
{
  for (size_t i = from; i < cap.n && i < CAP; i++) {
    const crtp_packet_t *pk = &cap.pk[i];
    if (pk->port == CRTP_PORT_PLATFORM && pk->channel == 2 && pk->size > 0 && pk->data[0] == type) {
      if (at != NULL) {
        *at = i;
      }
      return pk;
    }
  }
  return NULL;
}

static size_t count_app(size_t from, uint8_t type)
{
  size_t n = 0, at = from;
  while (find_app(at, type, &at) != NULL) {
    n++;
    at++;
  }
  return n;
}

static uint16_t param_id(const char *group, const char *name)
{
  for (uint16_t i = 0; i < sitl_param_var_count; i++) {
    if (strcmp(sitl_param_vars[i].toc.group, group) == 0 && strcmp(sitl_param_vars[i].toc.name, name) == 0) {
      return i;
    }
  }
  return 0xFFFF;
}

static uint16_t log_id(const char *group, const char *name)
{
  for (uint16_t i = 0; i < sitl_log_var_count; i++) {
    if (strcmp(sitl_log_vars[i].toc.group, group) == 0 && strcmp(sitl_log_vars[i].toc.name, name) == 0) {
      return i;
    }
  }
  return 0xFFFF;
}

static void set_param_u8(const char *group, const char *name, uint8_t value)
{
  uint16_t id = param_id(group, name);
  crtp_packet_t pk;
  crtp_init(&pk, CRTP_PORT_PARAM, 2);
  link_le_put(pk.data, id, 2);
  pk.data[2] = value;
  pk.size = 3;
  sitl_handle(&s, &pk);
}

static size_t p2p_frame(uint8_t id, float x, float y, float z, uint8_t *out)
{
  fc_vec3_t p = {x, y, z};
  return fc_p2p_encode(id, p, out, FC_P2P_FRAME_LEN);
}

static void test_formation_in_lockstep(void)
{
  crtp_sink_t out = {capture, &cap};
  CHECK_EQ(sitl_init(&s, 0x26, 1, out), 0);
  set_param_u8("fc", "posSource", 1);
  set_param_u8("fc", "formationControl", 1);
  CHECK_EQ(s.drone.core.params.pos_source, 1);
  CHECK_EQ(s.drone.core.params.formation_control, 1);

  /* a 10 ms log block with stateEstimate.x and fc.spSeq, started at t = 0 */
  uint16_t x_id = log_id("stateEstimate", "x"), sp_id = log_id("fc", "spSeq");
  crtp_packet_t pk;
  crtp_init(&pk, CRTP_PORT_LOG, 1);
  uint8_t create[] = {0x06, 1, SITL_LOG_FLOAT, (uint8_t)x_id, (uint8_t)(x_id >> 8), SITL_LOG_UINT32,
                      (uint8_t)sp_id, (uint8_t)(sp_id >> 8)};
  memcpy(pk.data, create, sizeof(create));
  pk.size = sizeof(create);
  sitl_handle(&s, &pk);
  uint8_t start[] = {0x03, 1, 1};
  memcpy(pk.data, start, sizeof(start));
  pk.size = sizeof(start);
  sitl_handle(&s, &pk);

  cap.n = 0;
  send_hello(LINK_CAP_TX_MIRROR | LINK_CAP_SETPOINT, LINK_HELLO_FLAG_LOCKSTEP, LINK_VERSION);
  const crtp_packet_t *ack = find_app(0, LINK_T_HELLO_ACK, NULL);
  CHECK(ack != NULL && ack->size == 15);
  if (ack != NULL) {
    CHECK_EQ(ack->data[1], 0);         /* upstream numbering restarts */
    CHECK_EQ(link_le_get(&ack->data[3], 2), SITL_LINK_CAPS);
    CHECK_EQ(ack->data[5], 1);
    CHECK_EQ(ack->data[6], 0x26);
    CHECK_EQ(link_le_get(&ack->data[7], 8), 0);
  }
  CHECK(s.lockstep);

  static uint8_t blob[FC_TEST_BLOB_MAX];
  fc_test_formation_t f;
  fc_test_five(&f);
  size_t blob_len = fc_test_encode(&f, blob, sizeof(blob));
  CHECK(blob_len > 100);
  send_table(blob, blob_len);
  const crtp_packet_t *res = find_app(0, LINK_T_TABLE_RESULT, NULL);
  CHECK(res != NULL && res->size == 5 && res->data[2] == 0 && link_le_get(&res->data[3], 2) == blob_len);
  CHECK(fc_active_table(&s.drone.core) != NULL);

  /* the DUT (0x26, follower) at (-1, -1, 1.5); its four neighbours at their nominal places */
  send_ideal(500, -1.0f, -1.0f, 1.5f);
  uint8_t frames[4][FC_P2P_FRAME_LEN];
  const uint8_t ids[4] = {0x17, 0x18, 0x19, 0x20};
  const float xy[4][2] = {{1.0f, 0.0f}, {0.33f, 1.0f}, {0.33f, -1.0f}, {-1.01f, 1.0f}};
  uint32_t crc = 0;
  for (unsigned i = 0; i < 4; i++) {
    size_t n = p2p_frame(ids[i], xy[i][0], xy[i][1], 1.5f, frames[i]);
    send_frame(frames[i], n, 1000u + i, 1500u + 1000u * i, -1);
    crc = link_crc32(crc, frames[i], n);
  }
  CHECK_EQ(s.queue.count, 5);        /* nothing happens before the ADVANCE */
  CHECK_EQ(s.drone.n.uwb_rx, 0);
  size_t mark = cap.n;
  send_advance(100000);

  size_t ack_at = 0;
  ack = find_app(mark, LINK_T_ACK, &ack_at);
  CHECK(ack != NULL && ack->size == 30);
  if (ack == NULL) {
    return;
  }
  CHECK_EQ(link_le_get(&ack->data[2], 8), 100000);
  CHECK_EQ(link_le_get(&ack->data[10], 4), 4);
  CHECK_EQ(link_le_get(&ack->data[14], 4), crc);
  CHECK_EQ(link_le_get(&ack->data[18], 2), 0);
  CHECK_EQ(link_le_get(&ack->data[20], 2), 0);
  CHECK_EQ(link_le_get(&ack->data[22], 4), s.drone.n.tx_count);
  CHECK(s.drone.n.tx_count >= 1);
  fc_setpoint_t sp;
  CHECK(fc_get_setpoint(&s.drone.core, &sp));
  CHECK_EQ(link_le_get(&ack->data[26], 4), sp.seq);
  CHECK_EQ(sp.seq, 4);               /* p2p mode: one law run per stored frame */
  CHECK_EQ(s.drone.core.stats.p2p[FC_P2P_STORED], 4);

  /* 10 log samples at 10, 20, ... 100 ms, all before the ACK, interleaved in time order with the
   * setpoints and TX mirrors (a TX is reported when it is scheduled, 500 us before its stamp) */
  size_t logs = 0;
  uint64_t last_t = 0;
  for (size_t i = mark; i < ack_at; i++) {
    const crtp_packet_t *p = &cap.pk[i];
    uint64_t t = 0;
    if (p->port == CRTP_PORT_LOG && p->channel == 2) {
      logs++;
      t = link_le_get(&p->data[1], 3) * 1000u;
      CHECK_EQ(t, 10000u * logs);
      float x;
      memcpy(&x, &p->data[4], 4);
      CHECK(x == -1.0f);
      CHECK_EQ(link_le_get(&p->data[8], 4), 4);
    } else if (p->port == CRTP_PORT_PLATFORM && p->data[0] == LINK_T_SETPOINT) {
      t = link_le_get(&p->data[6], 5);
    } else if (p->port == CRTP_PORT_PLATFORM && p->data[0] == LINK_T_UWB_TX + LINK_FORM_P2P) {
      t = link_le_get(&p->data[8], 5) - SITL_TX_DELAY_US;
    } else {
      continue;
    }
    CHECK(t >= last_t);                /* upstream in timestamp order */
    last_t = t;
  }
  CHECK_EQ(logs, 10);

  /* the DUT's first P2P TX: at the first radio event after the estimate (1.5 ms) + 500 us */
  const crtp_packet_t *tx = find_app(mark, LINK_T_UWB_TX + LINK_FORM_P2P, NULL);
  CHECK(tx != NULL && tx->size == 28);
  if (tx != NULL) {
    CHECK_EQ(link_le_get(&tx->data[8], 5), 2000);
    uint64_t want_ticks = (1000u + (500u * 638976u + 5u) / 10u) & 0xFFFFFFFFFFull; /* from rx 1000 at 1.5 ms */
    CHECK_EQ(link_le_get(&tx->data[3], 5), want_ticks);
    uint8_t want[FC_P2P_FRAME_LEN];
    p2p_frame(0x26, -1.0f, -1.0f, 1.5f, want);
    CHECK_EQ(tx->data[13], 0x26);
    CHECK(memcmp(&tx->data[14], &want[21], 14) == 0);
  }

  /* four setpoints; the last used every neighbour: world-frame velocity, z held at 1.5 m */
  CHECK_EQ(count_app(mark, LINK_T_SETPOINT), 4);
  size_t at = mark;
  const crtp_packet_t *spk = NULL;
  for (const crtp_packet_t *p; (p = find_app(at, LINK_T_SETPOINT, &at)) != NULL; at++) {
    spk = p;
  }
  CHECK(spk != NULL && spk->size == 30);
  if (spk != NULL) {
    CHECK_EQ(link_le_get(&spk->data[2], 4), 4);
    CHECK_EQ(link_le_get(&spk->data[6], 5), 4500);
    CHECK_EQ(spk->data[11], LINK_SP_VELOCITY);
    CHECK_EQ(spk->data[12], FC_SP_FULL);
    CHECK_EQ(spk->data[13], LINK_SP_FLAG_Z_HOLD);
    float v[4];
    memcpy(v, &spk->data[14], sizeof(v));
    CHECK(v[0] == sp.velocity.x && v[1] == sp.velocity.y && v[2] == sp.velocity.z);
    CHECK(v[3] == 1.5f);
    CHECK(v[0] != 0.0f || v[1] != 0.0f);  /* (-1, -1) is not the follower's equilibrium */
  }
  CHECK(s.setpoint.seq == 4 && s.setpoint.velocity.x == sp.velocity.x);

  /* time cannot go back: TIME_BACKWARDS, and the ACK keeps the time */
  mark = cap.n;
  send_advance(50000);
  const crtp_packet_t *err = find_app(mark, LINK_T_ERROR, NULL);
  CHECK(err != NULL && err->data[2] == LINK_E_TIME_BACKWARDS && err->data[3] == LINK_T_ADVANCE);
  ack = find_app(mark, LINK_T_ACK, NULL);
  CHECK(ack != NULL && link_le_get(&ack->data[2], 8) == 100000 && link_le_get(&ack->data[18], 2) == 1);


  /* more than 600 s in one step: TOO_FAR, time unchanged */
  mark = cap.n;
  send_advance(100000 + LINK_MAX_ADVANCE_US + 1);
  err = find_app(mark, LINK_T_ERROR, NULL);
  CHECK(err != NULL && err->data[2] == LINK_E_TOO_FAR);
  ack = find_app(mark, LINK_T_ACK, NULL);
  CHECK(ack != NULL && link_le_get(&ack->data[2], 8) == 100000);
  CHECK_EQ(s.now_us, 100000);

  /* a frame for a later window stays queued across an ADVANCE that does not reach it */
  uint8_t f5[FC_P2P_FRAME_LEN];
  size_t n5 = p2p_frame(0x17, 1.0f, 0.0f, 1.5f, f5);
  send_frame(f5, n5, 5, 80000, -1);  /* 180 ms */
  mark = cap.n;
  send_advance(150000);
  ack = find_app(mark, LINK_T_ACK, NULL);
  CHECK(ack != NULL && link_le_get(&ack->data[10], 4) == 5 && link_le_get(&ack->data[20], 2) == 1);
  CHECK_EQ(s.drone.core.stats.p2p[FC_P2P_STORED], 4);
  mark = cap.n;
  send_advance(200000);
  ack = find_app(mark, LINK_T_ACK, NULL);
  CHECK(ack != NULL && link_le_get(&ack->data[20], 2) == 0);
  CHECK_EQ(s.drone.core.stats.p2p[FC_P2P_STORED], 5);

  /* a lost fragment: reported, nothing assembled, the counters do not move */
  uint8_t big[80];
  memcpy(big, frames[0], FC_P2P_FRAME_LEN);
  memset(big + FC_P2P_FRAME_LEN, 0xEE, sizeof(big) - FC_P2P_FRAME_LEN);
  uint32_t rx_before = s.drone.n.uwb_rx;
  mark = cap.n;
  send_frame(big, sizeof(big), 7, 0, 1);
  CHECK_EQ(count_app(mark, LINK_T_ERROR), 3); /* SEQ_GAP + ORPHAN_CONT at packet 2, ORPHAN_CONT at 3 */
  err = find_app(mark, LINK_T_ERROR, NULL);
  CHECK(err != NULL && err->data[2] == LINK_E_SEQ_GAP);
  send_advance(210000);
  CHECK_EQ(s.drone.n.uwb_rx, rx_before);
  CHECK_EQ(s.frames, 5);
}

static void test_hybrid_and_timeouts(void)
{
  /* hybrid mode runs the law at every radio event, timeouts included (one each 500 ms) */
  uint32_t law_before = s.drone.core.stats.law_executions;
  uint32_t events_before = s.drone.n.events;
  set_param_u8("fc", "mode", 1);
  CHECK_EQ(s.drone.core.params.mode, 1);
  send_advance(5210000);
  uint32_t events = s.drone.n.events - events_before;
  CHECK(events >= 10);               /* >= 10 timeouts in 5 s, plus TX-done events */
  CHECK_EQ(s.drone.core.stats.law_executions - law_before, events);

  /* a rate: TX at exactly 20 Hz of DUT time, the tag's timeout shortened to each TX time */
  uint16_t rate_id = param_id("fc", "p2pTxRate");
  crtp_packet_t pk;
  crtp_init(&pk, CRTP_PORT_PARAM, 2);
  link_le_put(pk.data, rate_id, 2);
  link_le_put(&pk.data[2], 20, 2);
  pk.size = 4;
  sitl_handle(&s, &pk);
  CHECK_EQ(s.drone.core.params.p2p_tx_rate_hz, 20);
  send_advance(5800000);             /* the rate applies from the next radio event (a timeout) */
  uint32_t tx_before = s.drone.n.tx_count;
  size_t mark = cap.n;
  send_advance(6800000);
  CHECK_EQ(s.drone.n.tx_count - tx_before, 20);
  size_t at = mark;
  uint64_t prev = 0;
  for (const crtp_packet_t *p; (p = find_app(at, LINK_T_UWB_TX + LINK_FORM_P2P, &at)) != NULL; at++) {
    uint64_t t = link_le_get(&p->data[8], 5);
    CHECK(prev == 0 || t - prev == 50000);
    prev = t;
  }
}

static void test_link_errors(void)
{
  crtp_sink_t out = {capture, &cap};
  CHECK_EQ(sitl_init(&s, 0x26, 1, out), 0);
  cap.n = 0;
  /* ADVANCE in real time: NOT_LOCKSTEP and an ACK anyway (the bench never waits forever) */
  send_hello(0, 0, LINK_VERSION);
  send_advance(10);
  const crtp_packet_t *err = find_app(0, LINK_T_ERROR, NULL);
  CHECK(err != NULL && err->data[2] == LINK_E_NOT_LOCKSTEP);
  CHECK(find_app(0, LINK_T_ACK, NULL) != NULL);
  /* unsupported version: HELLO_ACK with our version, lockstep off, VERSION */
  cap.n = 0;
  send_hello(0, LINK_HELLO_FLAG_LOCKSTEP, 9);
  const crtp_packet_t *ack = find_app(0, LINK_T_HELLO_ACK, NULL);
  CHECK(ack != NULL && ack->data[2] == LINK_VERSION && ack->data[5] == 0);
  err = find_app(0, LINK_T_ERROR, NULL);
  CHECK(err != NULL && err->data[2] == LINK_E_VERSION);
  CHECK(!s.lockstep);
  /* a full queue: QUEUE_FULL for the 513th frame */
  send_hello(0, LINK_HELLO_FLAG_LOCKSTEP, LINK_VERSION);
  cap.n = 0;
  uint8_t f[FC_P2P_FRAME_LEN];
  size_t n = p2p_frame(0x17, 0, 0, 0, f);
  for (unsigned i = 0; i <= SITL_EVQ_CAP; i++) {
    send_frame(f, n, i, 1000u + i, -1);
  }
  CHECK_EQ(count_app(0, LINK_T_ERROR), 1);
  err = find_app(0, LINK_T_ERROR, NULL);
  CHECK(err != NULL && err->data[2] == LINK_E_QUEUE_FULL);
  CHECK_EQ(s.n.queue_full, 1);
  CHECK_EQ(s.frames, SITL_EVQ_CAP);
  /* a HELLO drops what was queued */
  send_hello(0, LINK_HELLO_FLAG_LOCKSTEP, LINK_VERSION);
  CHECK_EQ(s.queue.count, 0);
  /* TDoA3 frames: decoded ones reach the engine, malformed ones are counted */
  uint8_t tdoa[21 + 7] = {0x41, 0xDC};
  tdoa[13] = 3;
  tdoa[21] = 0x30;
  send_frame(tdoa, sizeof(tdoa), 1, 0, -1);
  CHECK_EQ(s.drone.tag.engine.stats.packetsReceived.rateCounter.count, 1);
  CHECK_EQ(s.drone.n.tdoa_bad, 0);
  tdoa[27] = 3; /* three remotes that are not there */
  send_frame(tdoa, sizeof(tdoa), 2, 0, -1);
  CHECK_EQ(s.drone.n.tdoa_bad, 1);
  CHECK_EQ(s.drone.tag.engine.stats.packetsReceived.rateCounter.count, 2);

  /* fc.posSource: an ideal sample is kept, and used as soon as the source switches to it */
  send_ideal(0, 1.0f, 2.0f, 3.0f);
  CHECK(s.drone.est_pos[0] == 0.0f && !s.drone.core.own_valid);
  set_param_u8("fc", "posSource", 1);
  CHECK(s.drone.est_pos[0] == 1.0f && s.drone.est_pos[2] == 3.0f && s.drone.core.own_valid);
  CHECK(s.drone.core.own_pos[1] == 2.0f);
  set_param_u8("fc", "posSource", 0); /* no EKF update yet: the estimate stays where it was */
  CHECK(s.drone.est_pos[0] == 1.0f);
}

static void send_plant(uint32_t dt_us, int32_t z_mm, int16_t qw, int16_t qx)
{
  uint8_t body[LINK_PLANT_BODY];
  memset(body, 0, sizeof(body));
  link_le_put(&body[0], dt_us, 3);
  link_le_put(&body[9], (uint32_t)z_mm, 3);
  link_le_put(&body[24], (uint16_t)qw, 2);
  link_le_put(&body[26], (uint16_t)qx, 2);
  const uint8_t header[3] = {LINK_T_PLANT_STATE, 0, LINK_PLANT_BODY};
  send_message(header, sizeof(header), body, sizeof(body), -1);
}

/* PLANT_STATE: announced, queued for its time, fed to the IMU; quadIsFlying once the body is
 * above its first height; a zero quaternion refused and counted. */
static void test_plant_state(void)
{
  crtp_sink_t out = {capture, &cap};
  CHECK_EQ(sitl_init(&s, 0x26, 1, out), 0);
  down_seq = 0;
  cap.n = 0;
  send_hello(0, LINK_HELLO_FLAG_LOCKSTEP, LINK_VERSION);
  size_t at = 0;
  const crtp_packet_t *ack = find_app(0, LINK_T_HELLO_ACK, &at);
  CHECK(ack != NULL && (link_le_get(&ack->data[3], 2) & LINK_CAP_PLANT_STATE) != 0);
  send_plant(5000, 0, 32767, 0); /* at 5 ms, on the floor, level */
  CHECK(!s.drone.imu.synth.have_body && s.queue.count == 1);
  send_advance(4000);
  CHECK(!s.drone.imu.synth.have_body);
  send_advance(10000);
  CHECK(s.drone.imu.synth.have_body && s.drone.imu.synth.body.t_us == 5000u);
  CHECK(s.drone.start_z == 0.0f && !s.drone.kalman.quad_is_flying);
  send_plant(0, 400, 23170, 23170); /* at 10 ms, 0.4 m up, rolled 90 degrees */
  send_advance(20000);
  /* the default rule: airborne, but the specific force lies on body y, not z: not flying */
  CHECK(!s.drone.kalman.quad_is_flying && s.drone.imu.synth.body.pos[2] == 0.4f);
  CHECK(s.drone.kalman.acc_latest.y > 0.5f); /* gravity's reaction on body y, through the low-pass */
  set_param_u8("sitl", "flying", 1); /* the firmware's rule: airborne is enough */
  send_advance(21000);
  CHECK(s.drone.kalman.quad_is_flying);
  set_param_u8("sitl", "flying", 0);
  send_advance(22000);
  CHECK(!s.drone.kalman.quad_is_flying);
  send_plant(0, 400, 0, 0);
  send_advance(23000);
  CHECK_EQ(s.drone.n.plant_refused, 1);
  CHECK_EQ(s.drone.imu.synth.bodies, 2);
}

int main(void)
{
  test_plant_state();
  test_formation_in_lockstep();
  test_hybrid_and_timeouts();
  test_link_errors();
  return LINK_TEST_EXIT("test_lockstep");
}
