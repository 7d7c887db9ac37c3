/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The flight ports of a standalone cf-sitl through sitl_handle: generic setpoints, external
 * position and the high-level commander move the standalone body (commander.h) that
 * stateEstimate reports; the memory port (memsys.h) holds a trajectory that start_trajectory
 * flies; a bench HELLO hands the DUT back to the bench (flight packets then only counted). */
#include <math.h>
#include <string.h>

#include "link_le.h"
#include "link_test.h"
#include "sitl.h"

typedef struct {
  crtp_packet_t pk[64];
  size_t n;
} capture_t;

static capture_t cap;
static sitl_t s;

static void capture(void *ctx, const crtp_packet_t *pk)
{
  capture_t *c = ctx;
  if (c->n < 64) {
    c->pk[c->n] = *pk;
  }
  c->n++;
}

static void put_f(uint8_t *p, float f)
{
  memcpy(p, &f, 4);
}

static void send(uint8_t port, uint8_t ch, const uint8_t *data, size_t n)
{
  crtp_packet_t pk;
  crtp_init(&pk, port, ch);
  memcpy(pk.data, data, n);
  pk.size = (uint8_t)n;
  sitl_handle(&s, &pk);
}

/* A generic setpoint [type, four floats] on 7:0. */
static void setpoint(uint8_t type, float a, float b, float c, float d)
{
  uint8_t p[17] = {type};
  put_f(&p[1], a);
  put_f(&p[5], b);
  put_f(&p[9], c);
  put_f(&p[13], d);
  send(CRTP_PORT_SETPOINT_GENERIC, 0, p, sizeof(p));
}

static void reset(void)
{
  memset(&cap, 0, sizeof(cap));
  crtp_sink_t sink = {capture, &cap};
  CHECK_EQ(sitl_init(&s, 0x26, 1, sink), 0);
}

static const float *at(uint64_t t_us)
{
  sitl_run_until(&s, t_us);
  return sitl_shown_pos(&s, t_us);
}

static bool near(float a, float b, float tol)
{
  return fabsf(a - b) <= tol;
}

static void test_setpoints(void)
{
  reset();
  CHECK(!s.body.active);
  CHECK(at(0)[0] == s.drone.est_pos[0]); /* no command yet: the estimate */
  setpoint(8, 0.5f, -0.25f, 0.1f, 90.0f); /* velocity world, yaw rate 90 deg/s */
  CHECK(s.body.active);
  const float *p = at(2000000);
  CHECK(near(p[0], 1.0f, 1e-4f) && near(p[1], -0.5f, 1e-4f) && near(p[2], 0.2f, 1e-4f));
  CHECK(near(s.body.yaw_deg, 180.0f, 1e-3f));
  CHECK(near(sitl_shown_vel(&s, 2000000)[0], 0.5f, 1e-6f));
  CHECK(near(s.body.distance_m, 2.0f * sqrtf(0.25f + 0.0625f + 0.01f), 1e-4f));

  /* hover: body-frame vx 1 m/s at yaw 180 deg moves world -x; z lags towards 1 m */
  setpoint(10, 1.0f, 0.0f, 0.0f, 1.0f);
  p = at(3000000);
  CHECK(near(p[0], 0.0f, 1e-3f) && near(p[1], -0.5f, 1e-3f));
  CHECK(near(p[2], 1.0f + (0.2f - 1.0f) * expf(-1.0f / SITL_BODY_TAU_S), 1e-4f));

  /* position: each axis lags towards the target, however the time is split */
  setpoint(7, 2.0f, 2.0f, 2.0f, 45.0f);
  float p0[3] = {p[0], p[1], p[2]};
  for (uint64_t t = 3100000; t <= 4000000; t += 100000) {
    (void)at(t);
  }
  float k = expf(-1.0f / SITL_BODY_TAU_S);
  for (unsigned i = 0; i < 3; i++) {
    CHECK(near(s.body.pos[i], 2.0f + (p0[i] - 2.0f) * k, 1e-4f));
  }
  CHECK(near(s.body.yaw_deg, 45.0f, 1e-6f));

  /* stop and notify-stop hold the body */
  const uint8_t stop[] = {0};
  send(CRTP_PORT_SETPOINT_GENERIC, 0, stop, 1);
  float held = at(4000000)[0];
  CHECK(near(at(5000000)[0], held, 1e-6f));
  CHECK_EQ(s.body.commands, 4);

  /* external position: the body jumps there */
  uint8_t ext[12];
  put_f(&ext[0], -1.0f);
  put_f(&ext[4], 0.5f);
  put_f(&ext[8], 0.25f);
  send(CRTP_PORT_LOCALIZATION, 0, ext, sizeof(ext));
  p = at(5000000);
  CHECK(p[0] == -1.0f && p[1] == 0.5f && p[2] == 0.25f);

  /* malformed and unsupported commands are refused and counted */
  setpoint(8, NAN, 0.0f, 0.0f, 0.0f);
  setpoint(6, 0.0f, 0.0f, 0.0f, 0.0f); /* full state: not supported */
  CHECK_EQ(s.body.refused, 2);
  CHECK_EQ(cap.n, 0u); /* nothing answers a setpoint */
}

static void hl_takeoff(uint8_t cmd, float height, float duration)
{
  uint8_t p[15] = {cmd, 0};
  put_f(&p[2], height);
  put_f(&p[6], 0.0f);
  p[10] = 1; /* use current yaw */
  put_f(&p[11], duration);
  send(SITL_CRTP_PORT_HL, 0, p, sizeof(p));
}

static void test_high_level(void)
{
  reset();
  hl_takeoff(7, 1.0f, 2.0f);
  CHECK(near(at(1000000)[2], 0.5f, 1e-5f));
  CHECK(near(sitl_shown_vel(&s, 1000000)[2], 0.5f, 1e-5f));
  CHECK(near(at(3000000)[2], 1.0f, 1e-6f));

  /* go_to relative (+1, 0, 0) over 2 s, then absolute (0, 1, 1) */
  uint8_t g[23] = {4, 0, 1};
  put_f(&g[3], 1.0f);
  put_f(&g[7], 0.0f);
  put_f(&g[11], 0.0f);
  put_f(&g[15], 0.0f);
  put_f(&g[19], 2.0f);
  send(SITL_CRTP_PORT_HL, 0, g, sizeof(g));
  CHECK(near(at(4000000)[0], 0.5f, 1e-5f));
  CHECK(near(at(6000000)[0], 1.0f, 1e-5f));
  uint8_t g2[24] = {12, 0, 0, 0};
  put_f(&g2[4], 0.0f);
  put_f(&g2[8], 1.0f);
  put_f(&g2[12], 1.0f);
  put_f(&g2[16], 0.0f);
  put_f(&g2[20], 1.0f);
  send(SITL_CRTP_PORT_HL, 0, g2, sizeof(g2));
  const float *p = at(8000000);
  CHECK(near(p[0], 0.0f, 1e-6f) && near(p[1], 1.0f, 1e-6f));

  /* a one-piece trajectory in the trajectory memory: x = t, y = 0.5 t^2, z = 1, 2 s long */
  float piece[33] = {0};
  piece[1] = 1.0f;        /* x: c1 */
  piece[8 + 2] = 0.5f;    /* y: c2 */
  piece[16] = 1.0f;       /* z: c0 */
  piece[32] = 2.0f;       /* duration */
  uint8_t bytes[sizeof(piece)];
  memcpy(bytes, piece, sizeof(piece));
  for (size_t off = 0; off < sizeof(bytes); off += 20) {
    size_t n = sizeof(bytes) - off < 20 ? sizeof(bytes) - off : 20;
    uint8_t w[25] = {0};
    link_le_put(&w[1], off, 4);
    memcpy(&w[5], &bytes[off], n);
    size_t before = cap.n;
    send(CRTP_PORT_MEM, 2, w, 5 + n);
    CHECK(cap.n == before + 1 && cap.pk[before].size == 6 && cap.pk[before].data[5] == 0);
  }
  uint8_t def[9] = {6, 3, 0, 0, 0, 0, 0, 0, 1}; /* id 3, location 0 (invalid): refused */
  send(SITL_CRTP_PORT_HL, 0, def, sizeof(def));
  CHECK_EQ(s.body.refused, 1);
  def[2] = 1; /* the trajectory memory, poly4d, offset 0, 1 piece */
  send(SITL_CRTP_PORT_HL, 0, def, sizeof(def));
  uint8_t start[9] = {5, 0, 1, 0, 3}; /* relative, forward, id 3 */
  put_f(&start[5], 2.0f);              /* time scale 2: half speed */
  send(SITL_CRTP_PORT_HL, 0, start, sizeof(start));
  p = at(10000000); /* 2 s at half speed: trajectory time 1 s */
  CHECK(near(p[0], 1.0f, 1e-5f) && near(p[1], 1.5f, 1e-5f) && near(p[2], 1.0f, 1e-5f));
  p = at(20000000); /* past its end: holds the end */
  CHECK(near(p[0], 2.0f, 1e-5f) && near(p[1], 3.0f, 1e-5f));

  /* land, stop */
  hl_takeoff(8, 0.0f, 1.0f);
  CHECK(near(at(21000000)[2], 0.0f, 1e-6f));
  const uint8_t stop[] = {3, 0};
  send(SITL_CRTP_PORT_HL, 0, stop, 2);
  CHECK(s.body.mode == SITL_BODY_HOLD);
  CHECK_EQ(s.body.refused, 1);

  /* an undefined trajectory id is refused */
  start[4] = 9;
  send(SITL_CRTP_PORT_HL, 0, start, sizeof(start));
  CHECK_EQ(s.body.refused, 2);
}

static void test_memory(void)
{
  reset();
  const uint8_t nbr[] = {1};
  send(CRTP_PORT_MEM, 0, nbr, 1);
  CHECK(cap.pk[0].size == 2 && cap.pk[0].data[0] == 1 && cap.pk[0].data[1] == 1);
  const uint8_t details[] = {2, 0};
  send(CRTP_PORT_MEM, 0, details, 2);
  CHECK(cap.pk[1].size == 15 && cap.pk[1].data[2] == SITL_MEM_TYPE_TRAJ);
  CHECK_EQ(link_le_get(&cap.pk[1].data[3], 4), SITL_MEM_TRAJ_SIZE);
  const uint8_t unknown[] = {2, 1};
  send(CRTP_PORT_MEM, 0, unknown, 2);
  CHECK(cap.pk[2].size == 2);

  uint8_t w[9] = {0, 0x10, 0, 0, 0, 0xAA, 0xBB, 0xCC, 0xDD};
  send(CRTP_PORT_MEM, 2, w, sizeof(w));
  CHECK(cap.pk[3].size == 6 && memcmp(cap.pk[3].data, w, 5) == 0 && cap.pk[3].data[5] == 0);
  uint8_t r[6] = {0, 0x10, 0, 0, 0, 4};
  send(CRTP_PORT_MEM, 1, r, sizeof(r));
  CHECK(cap.pk[4].size == 10 && cap.pk[4].data[5] == 0 && memcmp(&cap.pk[4].data[6], &w[5], 4) == 0);

  /* outside the memory, or another id: EIO, nothing written */
  uint8_t far[7] = {0, 0xFF, 0x0F, 0, 0, 1, 2}; /* 4095 + 2 bytes */
  send(CRTP_PORT_MEM, 2, far, sizeof(far));
  CHECK(cap.pk[5].data[5] == 5 && s.mem.traj[4095] == 0);
  uint8_t other[6] = {1, 0, 0, 0, 0, 1};
  send(CRTP_PORT_MEM, 1, other, sizeof(other));
  CHECK(cap.pk[6].size == 6 && cap.pk[6].data[5] == 5);
  CHECK_EQ(s.mem.writes, 1);
}

static void test_bench_takes_over(void)
{
  reset();
  setpoint(8, 1.0f, 0.0f, 0.0f, 0.0f);
  CHECK(s.body.active);
  uint8_t hello[6] = {LINK_T_HELLO, 0, LINK_VERSION, 0, 0, 0};
  send(CRTP_PORT_PLATFORM, 2, hello, sizeof(hello));
  CHECK(s.bench && !s.body.active);
  setpoint(8, 1.0f, 0.0f, 0.0f, 0.0f);
  CHECK(!s.body.active);
  CHECK_EQ(s.n.crtp_ignored, 1);
  CHECK(at(1000000) == s.drone.est_pos);
  sitl_link_lost(&s, true); /* cf-sitl --lockstep: frozen for a bench, never the body */
  setpoint(8, 1.0f, 0.0f, 0.0f, 0.0f);
  CHECK(!s.body.active);
  CHECK_EQ(s.n.crtp_ignored, 2);
  sitl_link_lost(&s, false); /* the next client finds cf-sitl standalone again */
  setpoint(8, 1.0f, 0.0f, 0.0f, 0.0f);
  CHECK(s.body.active);
  const float start = s.drone.est_pos[0]; /* the body starts at the estimate, which moves on */
  (void)at(2000000);
  float x = s.body.pos[0], flown = s.body.distance_m;
  CHECK(near(x, start + 1.0f, 1e-4f));
  sitl_link_lost(&s, false); /* the body holds where it is, its path length kept */
  CHECK(s.body.active && s.body.mode == SITL_BODY_HOLD);
  CHECK(at(3000000)[0] == x && s.body.distance_m == flown);
}

int main(void)
{
  test_setpoints();
  test_high_level();
  test_memory();
  test_bench_takes_over();
  return LINK_TEST_EXIT("test_commander");
}
