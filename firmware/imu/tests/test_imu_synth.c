/* SPDX-License-Identifier: GPL-3.0-or-later */
/* imu_synth: gravity and acceleration through the attitude, rate in deg/s, hold and propagation
 * between states, the noise figures and offsets, refused states. */
#include <math.h>
#include <string.h>

#include "imu_synth.h"
#include "link_test.h"

#define PI_F 3.14159265f

static int near(float a, float b, float tol)
{
  return fabsf(a - b) <= tol;
}

static imu_body_t level(uint64_t t_us)
{
  imu_body_t b;
  memset(&b, 0, sizeof(b));
  b.t_us = t_us;
  b.q[0] = 1.0f;
  return b;
}

static void test_exact(void)
{
  imu_synth_t s;
  imu_sample_t o;
  imu_synth_init(&s, 7);
  imu_synth_set_noise(&s, false);
  imu_synth_sample(&s, 0, &o); /* no state yet: level at rest */
  CHECK(o.acc_g[0] == 0.0f && o.acc_g[1] == 0.0f && o.acc_g[2] == 1.0f);
  CHECK(o.gyro_dps[0] == 0.0f && o.gyro_dps[2] == 0.0f);

  imu_body_t b = level(1000);
  b.acc[0] = 0.981f; /* 0.1 g forward, level: the accelerometer sees it on x */
  b.acc[2] = -9.81f; /* free fall: z reads 0 */
  CHECK(imu_synth_set_body(&s, &b));
  imu_synth_sample(&s, 1000, &o);
  CHECK(near(o.acc_g[0], 0.1f, 1e-6f) && near(o.acc_g[2], 0.0f, 1e-6f));

  /* rolled 90 deg about x (body y = world z): gravity's reaction shows on body y */
  b = level(2000);
  b.q[0] = b.q[1] = sqrtf(0.5f);
  CHECK(imu_synth_set_body(&s, &b));
  imu_synth_sample(&s, 2000, &o);
  CHECK(near(o.acc_g[0], 0.0f, 1e-6f) && near(o.acc_g[1], 1.0f, 1e-6f) && near(o.acc_g[2], 0.0f, 1e-6f));

  /* yawed 90 deg (body x = world y): a world-y acceleration is body-x */
  b = level(3000);
  b.q[0] = b.q[3] = sqrtf(0.5f);
  b.acc[1] = 9.81f;
  CHECK(imu_synth_set_body(&s, &b));
  imu_synth_sample(&s, 3000, &o);
  CHECK(near(o.acc_g[0], 1.0f, 1e-6f) && near(o.acc_g[1], 0.0f, 1e-6f) && near(o.acc_g[2], 1.0f, 1e-6f));

  /* an unnormalised quaternion is normalised */
  b = level(4000);
  b.q[0] = 2.0f;
  CHECK(imu_synth_set_body(&s, &b));
  CHECK(s.body.q[0] == 1.0f);
}

static void test_hold_and_propagate(void)
{
  imu_synth_t s;
  imu_sample_t o;
  imu_synth_init(&s, 7);
  imu_synth_set_noise(&s, false);
  imu_body_t b = level(10000);
  b.omega[0] = PI_F; /* rolling at 180 deg/s */
  CHECK(imu_synth_set_body(&s, &b));
  imu_synth_sample(&s, 10000, &o);
  CHECK(near(o.gyro_dps[0], 180.0f, 1e-3f) && near(o.acc_g[2], 1.0f, 1e-6f));
  imu_synth_sample(&s, 5000, &o); /* before the state: unpropagated */
  CHECK(near(o.acc_g[2], 1.0f, 1e-6f));
  /* 50 ms later: rolled 9 deg, gravity's reaction partly on body y; the rate held */
  imu_synth_sample(&s, 60000, &o);
  const float roll = PI_F * 0.05f;
  CHECK(near(o.acc_g[1], sinf(roll), 1e-5f) && near(o.acc_g[2], cosf(roll), 1e-5f));
  CHECK(near(o.gyro_dps[0], 180.0f, 1e-3f));
  /* propagation stops IMU_PROPAGATE_MAX_US after the state */
  imu_synth_sample(&s, 10000 + IMU_PROPAGATE_MAX_US + 500000, &o);
  const float held = PI_F * (float)IMU_PROPAGATE_MAX_US * 1e-6f;
  CHECK(near(o.acc_g[1], sinf(held), 1e-4f) && near(o.acc_g[2], cosf(held), 1e-4f));
}

static void test_refused(void)
{
  imu_synth_t s;
  imu_synth_init(&s, 7);
  imu_body_t b = level(0);
  b.q[0] = 0.0f;
  CHECK(!imu_synth_set_body(&s, &b));
  b = level(0);
  b.acc[1] = NAN;
  CHECK(!imu_synth_set_body(&s, &b));
  b = level(0);
  b.omega[2] = INFINITY;
  CHECK(!imu_synth_set_body(&s, &b));
  CHECK(!s.have_body && s.bodies == 0);
}

/* At rest over 20 000 samples: mean = offset, standard deviation = density x sqrt(500 Hz). */
static void test_noise(void)
{
  imu_synth_t s;
  imu_sample_t o;
  imu_synth_init(&s, 1234);
  imu_body_t b = level(0);
  CHECK(imu_synth_set_body(&s, &b));
  const int n = 20000;
  double sum[6] = {0}, sq[6] = {0};
  for (int k = 0; k < n; k++) {
    imu_synth_sample(&s, (uint64_t)k * 1000u, &o);
    for (int i = 0; i < 3; i++) {
      const double a = (double)o.acc_g[i], w = (double)o.gyro_dps[i];
      sum[i] += a;
      sq[i] += a * a;
      sum[3 + i] += w;
      sq[3 + i] += w * w;
    }
  }
  const double acc_sigma = 175e-6 * sqrt(500.0), gyro_sigma = 0.014 * sqrt(500.0);
  for (int i = 0; i < 3; i++) {
    const double acc_mean = sum[i] / n, gyro_mean = sum[3 + i] / n;
    const double acc_sd = sqrt(sq[i] / n - acc_mean * acc_mean);
    const double gyro_sd = sqrt(sq[3 + i] / n - gyro_mean * gyro_mean);
    CHECK(fabs(acc_mean - (i == 2 ? 1.0 : 0.0) - (double)s.acc_offset_g[i]) < 4.0 * acc_sigma / sqrt(n));
    CHECK(fabs(gyro_mean - (double)s.gyro_offset_dps[i]) < 4.0 * gyro_sigma / sqrt(n));
    CHECK(fabs(acc_sd / acc_sigma - 1.0) < 0.05 && fabs(gyro_sd / gyro_sigma - 1.0) < 0.05);
    CHECK(fabsf(s.acc_offset_g[i]) < 5.0f * IMU_ACC_OFFSET_G && s.acc_offset_g[i] != 0.0f);
    CHECK(fabsf(s.gyro_offset_dps[i]) < 5.0f * IMU_GYRO_OFFSET_DPS && s.gyro_offset_dps[i] != 0.0f);
  }
  /* the same seed draws the same drone; another seed another */
  imu_synth_t a, c;
  imu_synth_init(&a, 1234);
  imu_synth_init(&c, 1235);
  CHECK(memcmp(a.acc_offset_g, s.acc_offset_g, sizeof(a.acc_offset_g)) == 0);
  CHECK(memcmp(a.acc_offset_g, c.acc_offset_g, sizeof(a.acc_offset_g)) != 0);
}

int main(void)
{
  test_exact();
  test_hold_and_propagate();
  test_refused();
  test_noise();
  return LINK_TEST_EXIT("test_imu_synth");
}
