/* SPDX-License-Identifier: GPL-3.0-or-later */
/* imu_plant (the Crazyflie app's IMU from the plant): the real chip before the first state and
 * after the timeout, golden counts of a level and a rolled body, the real chip's offsets taken
 * over, saturation, the state published only whole, refused and malformed PLANT_STATE frames,
 * and random link traffic that never crashes it. PLANT_STATE frames go through firmware/link's
 * reassembler, as on the Crazyflie. */
#include <math.h>
#include <string.h>

#include "imu_plant.h"
#include "link_le.h"
#include "link_test.h"

#define T0 2000000u /* a state's arrival, us */

static link_rx_t rx;

/* A PLANT_STATE as the bench sends it (LINK_FRAMES.md §4): start packet and its CONT, through the
 * reassembler; the decoded message. */
static link_msg_t plant_frame(const int32_t pos_mm[3], const int16_t q[4], const int16_t omega_mrad[3])
{
  uint8_t body[LINK_PLANT_BODY];
  memset(body, 0, sizeof(body));
  for (int k = 0; k < 3; k++) {
    link_le_put(&body[3 + 3 * k], (uint32_t)pos_mm[k] & 0xFFFFFFu, 3);
    link_le_put(&body[32 + 2 * k], (uint16_t)omega_mrad[k], 2);
  }
  for (int k = 0; k < 4; k++) {
    link_le_put(&body[24 + 2 * k], (uint16_t)q[k], 2);
  }
  link_rx_init(&rx);
  uint8_t seq = 0;
  uint8_t start[30] = {LINK_T_PLANT_STATE, seq++, LINK_PLANT_BODY};
  memcpy(&start[3], body, 27);
  uint8_t cont[13] = {LINK_T_CONT, seq++};
  memcpy(&cont[2], &body[27], 11);
  link_rx_result_t res;
  link_rx_feed(&rx, start, sizeof(start), &res);
  CHECK(!res.has_msg && res.nerr == 0);
  link_rx_feed(&rx, cont, sizeof(cont), &res);
  CHECK(res.has_msg && res.nerr == 0 && res.msg.kind == LINK_MSG_PLANT_STATE);
  return res.msg;
}

static const int32_t ORIGIN[3] = {0, 0, 0};
static const int16_t LEVEL[4] = {32767, 0, 0, 0};
static const int16_t STILL[3] = {0, 0, 0};

/* The synthesiser's exact truth (no noise, no offsets) from the next sample on. */
static void exact(imu_plant_t *p, uint64_t now_us)
{
  int16_t raw[3] = {0, 0, 0};
  CHECK(imu_plant_gyro(p, now_us, raw));
  imu_synth_set_noise(&p->synth, false);
}

static void test_real_until_the_first_state(void)
{
  imu_plant_t p;
  memset(&p, 0, sizeof(p));
  int16_t g[3] = {5, -3, 2}, a[3] = {10, -20, 1373};
  CHECK(!imu_plant_gyro(&p, 1000u, g));
  CHECK(!imu_plant_accel(&p, 1000u, a));
  CHECK(g[0] == 5 && g[1] == -3 && g[2] == 2);
  CHECK(a[0] == 10 && a[1] == -20 && a[2] == 1373);
  CHECK_EQ(p.real_samples, 2);
  CHECK_EQ(p.synth_samples, 0);
}

static void test_level_still_body(void)
{
  imu_plant_t p;
  memset(&p, 0, sizeof(p));
  imu_plant_seed(&p, 7u);
  link_msg_t m = plant_frame(ORIGIN, LEVEL, STILL);
  CHECK(imu_plant_state(&p, &m, T0));
  exact(&p, T0);
  int16_t g[3] = {111, 111, 111}, a[3] = {111, 111, 111};
  CHECK(imu_plant_gyro(&p, T0 + 1000u, g));
  CHECK(imu_plant_accel(&p, T0 + 1000u, a));
  /* +1 g on z at +-24 g: 65536 / 48 = 1365.33 counts */
  CHECK(g[0] == 0 && g[1] == 0 && g[2] == 0);
  CHECK(a[0] == 0 && a[1] == 0 && a[2] == 1365);
  CHECK_EQ(p.states, 1);
}

/* Rolled 30 degrees about x, turning at 0.1 rad/s about x: gravity on +y and +z, the rate in counts. */
static void test_rolled_body(void)
{
  imu_plant_t p;
  memset(&p, 0, sizeof(p));
  const int16_t roll30[4] = {31651, 8481, 0, 0}; /* cos 15 deg, sin 15 deg */
  const int16_t rate[3] = {100, 0, -50};         /* mrad/s */
  const int32_t up[3] = {1000, -2000, 400};
  link_msg_t m = plant_frame(up, roll30, rate);
  CHECK(imu_plant_state(&p, &m, T0));
  exact(&p, T0);
  int16_t g[3], a[3];
  CHECK(imu_plant_gyro(&p, T0, g));
  CHECK(imu_plant_accel(&p, T0, a));
  /* 0.1 rad/s = 5.7296 deg/s = 93.87 counts; -0.05 rad/s = -46.94 counts */
  CHECK(g[0] == 94 && g[1] == 0 && g[2] == -47);
  /* R^T e_z = (0, sin 30, cos 30) g = (0, 682.67, 1182.41) counts */
  CHECK(a[0] == 0 && a[1] == 683 && a[2] == 1182);
}

static void test_real_again_after_the_timeout(void)
{
  imu_plant_t p;
  memset(&p, 0, sizeof(p));
  link_msg_t m = plant_frame(ORIGIN, LEVEL, STILL);
  CHECK(imu_plant_state(&p, &m, T0));
  int16_t a[3] = {1, 2, 3};
  CHECK(imu_plant_accel(&p, T0 + IMU_PLANT_TIMEOUT_US, a));
  int16_t late[3] = {1, 2, 3};
  CHECK(!imu_plant_accel(&p, T0 + IMU_PLANT_TIMEOUT_US + 1u, late));
  CHECK(late[0] == 1 && late[1] == 2 && late[2] == 3);
  CHECK(!p.synthesising);
  CHECK(imu_plant_state(&p, &m, T0 + 2u * IMU_PLANT_TIMEOUT_US));
  CHECK(imu_plant_accel(&p, T0 + 2u * IMU_PLANT_TIMEOUT_US + 1000u, late));
  CHECK_EQ(p.synth_samples, 2);
  CHECK_EQ(p.real_samples, 1);
}

/* The synthesised chip takes the real chip's offsets (the mean while it passed): what the firmware
 * calibrated at start-up stays right. */
static void test_real_offsets_taken_over(void)
{
  imu_plant_t p;
  memset(&p, 0, sizeof(p));
  imu_plant_seed(&p, 3u);
  for (unsigned i = 0; i < 2u * IMU_PLANT_MEAN_SAMPLES; i++) {
    int16_t g[3] = {(int16_t)(i % 2u ? 6 : 4), -3, 2}, a[3] = {10, -20, 1373};
    CHECK(!imu_plant_gyro(&p, 1000u * i, g));
    CHECK(!imu_plant_accel(&p, 1000u * i, a));
  }
  CHECK_EQ(p.real_gyro.n, IMU_PLANT_MEAN_SAMPLES);
  link_msg_t m = plant_frame(ORIGIN, LEVEL, STILL);
  CHECK(imu_plant_state(&p, &m, T0));
  double gs[3] = {0, 0, 0}, as[3] = {0, 0, 0};
  const unsigned n = 2000u;
  for (unsigned i = 0; i < n; i++) {
    int16_t g[3] = {0, 0, 0}, a[3] = {0, 0, 0};
    const uint64_t t = T0 + 200u * (i % 2000u); /* within the timeout */
    CHECK(imu_plant_gyro(&p, t, g));
    CHECK(imu_plant_accel(&p, t, a));
    for (int k = 0; k < 3; k++) {
      gs[k] += g[k];
      as[k] += a[k];
    }
  }
  const double want_g[3] = {5, -3, 2}, want_a[3] = {10, -20, 1373};
  for (int k = 0; k < 3; k++) {
    CHECK(fabs(gs[k] / n - want_g[k]) < 0.5); /* noise: 5 counts per sample */
    CHECK(fabs(as[k] / n - want_a[k]) < 0.5); /* noise: 3 counts per sample */
  }
}

static void test_saturates_as_the_chip(void)
{
  imu_plant_t p;
  memset(&p, 0, sizeof(p));
  link_msg_t m;
  memset(&m, 0, sizeof(m));
  m.kind = LINK_MSG_PLANT_STATE;
  m.q[0] = 1.0f;
  m.omega[0] = 40.0f;  /* 2292 deg/s */
  m.omega[1] = -40.0f;
  m.acc[2] = 300.0f;   /* 31.6 g with gravity */
  CHECK(imu_plant_state(&p, &m, T0));
  exact(&p, T0);
  int16_t g[3], a[3];
  CHECK(imu_plant_gyro(&p, T0, g));
  CHECK(imu_plant_accel(&p, T0, a));
  CHECK(g[0] == 32767 && g[1] == -32768 && g[2] == 0);
  CHECK(a[2] == 32767);
}

/* A state published while the sensor side reads is taken only once whole. */
static void test_state_taken_only_whole(void)
{
  imu_plant_t p;
  memset(&p, 0, sizeof(p));
  link_msg_t m = plant_frame(ORIGIN, LEVEL, STILL);
  CHECK(imu_plant_state(&p, &m, T0));
  exact(&p, T0);
  p.seq++;                    /* the link side is writing the next one */
  p.inbox.q[0] = 0.70710678f; /* half written: rolled 90 degrees */
  p.inbox.q[1] = 0.70710678f;
  int16_t a[3];
  CHECK(imu_plant_accel(&p, T0 + 1000u, a));
  CHECK(a[1] == 0 && a[2] == 1365); /* still the level one */
  p.seq++;                    /* done */
  CHECK(imu_plant_accel(&p, T0 + 1000u, a));
  CHECK(a[1] == 1365 && a[2] == 0);
}

static void test_refused_frames(void)
{
  imu_plant_t p;
  memset(&p, 0, sizeof(p));
  link_rx_result_t res;
  /* short start packet, and a body_len other than 38 */
  const uint8_t shorter[2] = {LINK_T_PLANT_STATE, 40};
  uint8_t other[30] = {LINK_T_PLANT_STATE, 41, LINK_PLANT_BODY - 1u};
  link_rx_feed(&rx, shorter, sizeof(shorter), &res);
  CHECK(!res.has_msg && res.nerr >= 1);
  for (unsigned i = 0; i < res.nerr; i++) {
    imu_plant_link_error(&p, &res.err[i]);
  }
  link_rx_feed(&rx, other, sizeof(other), &res);
  CHECK(!res.has_msg && res.nerr >= 1);
  for (unsigned i = 0; i < res.nerr; i++) {
    imu_plant_link_error(&p, &res.err[i]);
  }
  CHECK_EQ(p.refused, 2);
  /* a zero quaternion */
  const int16_t zero[4] = {0, 0, 0, 0};
  link_msg_t m = plant_frame(ORIGIN, zero, STILL);
  CHECK(!imu_plant_state(&p, &m, T0));
  /* not a PLANT_STATE */
  m.kind = LINK_MSG_IDEAL_POS;
  m.q[0] = 1.0f;
  CHECK(!imu_plant_state(&p, &m, T0));
  CHECK_EQ(p.refused, 4);
  CHECK_EQ(p.states, 0);
  int16_t a[3] = {1, 2, 3};
  CHECK(!imu_plant_accel(&p, T0, a));
  CHECK(a[0] == 1 && a[1] == 2 && a[2] == 3);
}

/* Random packets (PLANT_STATE starts and CONTs of random lengths and bytes, and other types) through
 * the reassembler and imu_plant, with samples in between: no crash (this test also runs under
 * ASan+UBSan), every decoded PLANT_STATE taken or refused. */
static void test_random_traffic(void)
{
  imu_plant_t p;
  memset(&p, 0, sizeof(p));
  link_rx_t r;
  link_rx_init(&r);
  uint64_t x = 0x9E3779B97F4A7C15ull;
  uint32_t decoded = 0;
  uint8_t seq = 0;
  for (unsigned i = 0; i < 20000u; i++) {
    uint8_t pkt[LINK_MTU];
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    const unsigned kind = (unsigned)((x >> 40) % 3u); /* a CONT, a PLANT_STATE start, anything */
    size_t len = (size_t)(x % (LINK_MTU + 1u));
    if ((x >> 50) % 2u == 0u) {
      len = kind == 0u ? 13u : kind == 1u ? 30u : len; /* the lengths of a well-formed pair */
    }
    for (size_t k = 0; k < len; k++) {
      pkt[k] = (uint8_t)(x >> (8u * (k % 8u))) ^ (uint8_t)(k * 31u);
    }
    if (len > 0) {
      pkt[0] = kind == 0u ? LINK_T_CONT : kind == 1u ? LINK_T_PLANT_STATE : pkt[0];
    }
    if (len > 1 && (x >> 56) % 8u != 0u) {
      pkt[1] = seq++; /* mostly in sequence */
    }
    if (len > 2 && kind == 1u && (x >> 52) % 4u != 0u) {
      pkt[2] = LINK_PLANT_BODY;
    }
    link_rx_result_t res;
    link_rx_feed(&r, pkt, len, &res);
    for (unsigned k = 0; k < res.nerr; k++) {
      imu_plant_link_error(&p, &res.err[k]);
    }
    if (res.has_msg && res.msg.kind == LINK_MSG_PLANT_STATE) {
      decoded++;
      (void)imu_plant_state(&p, &res.msg, 1000u * i);
    }
    int16_t g[3] = {1, 1, 1}, a[3] = {1, 1, 1};
    (void)imu_plant_gyro(&p, 1000u * i, g);
    (void)imu_plant_accel(&p, 1000u * i, a);
  }
  CHECK(decoded > 0);
  CHECK(p.states > 0 && p.states <= decoded);
  CHECK(p.refused > 0);
  CHECK_EQ(p.synth_samples + p.real_samples, 40000);
}

int main(void)
{
  link_rx_init(&rx);
  test_real_until_the_first_state();
  test_level_still_body();
  test_rolled_body();
  test_real_again_after_the_timeout();
  test_real_offsets_taken_over();
  test_saturates_as_the_chip();
  test_state_taken_only_whole();
  test_refused_frames();
  test_random_traffic();
  return LINK_TEST_EXIT("test_imu_plant");
}
