/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The BMI088 from the body's state; the model and its sources are in imu_synth.h. */
#include "imu_synth.h"

#include <math.h>
#include <string.h>

#define TWO_PI 6.2831853f
#define RAD_TO_DEG 57.29578f

static uint64_t next_u64(imu_synth_t *s)
{
  uint64_t z = (s->rng += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/* Uniform in (0, 1]. */
static float uniform(imu_synth_t *s)
{
  return ((float)(next_u64(s) >> 40) + 1.0f) / 16777216.0f;
}

static float normal(imu_synth_t *s)
{
  if (s->has_spare) {
    s->has_spare = false;
    return s->spare;
  }
  const float r = sqrtf(-2.0f * logf(uniform(s)));
  const float a = TWO_PI * uniform(s);
  s->spare = r * sinf(a);
  s->has_spare = true;
  return r * cosf(a);
}

void imu_synth_init(imu_synth_t *s, uint32_t seed)
{
  memset(s, 0, sizeof(*s));
  s->rng = 0x1B3D088ull ^ ((uint64_t)seed << 32);
  s->noise = true;
  for (int i = 0; i < 3; i++) {
    s->acc_offset_g[i] = IMU_ACC_OFFSET_G * normal(s);
    s->gyro_offset_dps[i] = IMU_GYRO_OFFSET_DPS * normal(s);
  }
  s->body.q[0] = 1.0f;
}

void imu_synth_set_noise(imu_synth_t *s, bool on)
{
  s->noise = on;
}

static bool finite3(const float v[3])
{
  return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]);
}

static float norm2(const float q[4])
{
  return q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
}

bool imu_synth_body_valid(const imu_body_t *b)
{
  const float n2 = norm2(b->q);
  return finite3(b->pos) && finite3(b->vel) && finite3(b->acc) && finite3(b->omega) &&
         isfinite(n2) && n2 > 1e-6f;
}

bool imu_synth_set_body(imu_synth_t *s, const imu_body_t *b)
{
  if (!imu_synth_body_valid(b)) {
    return false;
  }
  const float n2 = norm2(b->q);
  s->body = *b;
  const float inv = 1.0f / sqrtf(n2);
  for (int i = 0; i < 4; i++) {
    s->body.q[i] *= inv;
  }
  s->have_body = true;
  s->bodies++;
  return true;
}

/* q <- q (x) exp(omega h / 2): the attitude after rotating at the body rate omega for h s. */
static void propagate(float q[4], const float omega[3], float h)
{
  const float wx = omega[0], wy = omega[1], wz = omega[2];
  const float rate = sqrtf(wx * wx + wy * wy + wz * wz);
  const float half = 0.5f * rate * h;
  if (!(half > 0.0f)) {
    return;
  }
  const float c = cosf(half), k = sinf(half) / rate;
  const float d[4] = {c, wx * k, wy * k, wz * k};
  const float a[4] = {q[0], q[1], q[2], q[3]};
  q[0] = a[0] * d[0] - a[1] * d[1] - a[2] * d[2] - a[3] * d[3];
  q[1] = a[0] * d[1] + a[1] * d[0] + a[2] * d[3] - a[3] * d[2];
  q[2] = a[0] * d[2] - a[1] * d[3] + a[2] * d[0] + a[3] * d[1];
  q[3] = a[0] * d[3] + a[1] * d[2] - a[2] * d[1] + a[3] * d[0];
}

/* v_body = R^T v_world for the body-to-world rotation q. */
static void to_body(const float q[4], const float v[3], float out[3])
{
  const float w = q[0], x = q[1], y = q[2], z = q[3];
  const float r[3][3] = {
      {1.0f - 2.0f * (y * y + z * z), 2.0f * (x * y - w * z), 2.0f * (x * z + w * y)},
      {2.0f * (x * y + w * z), 1.0f - 2.0f * (x * x + z * z), 2.0f * (y * z - w * x)},
      {2.0f * (x * z - w * y), 2.0f * (y * z + w * x), 1.0f - 2.0f * (x * x + y * y)},
  };
  for (int i = 0; i < 3; i++) {
    out[i] = r[0][i] * v[0] + r[1][i] * v[1] + r[2][i] * v[2];
  }
}

void imu_synth_truth(const imu_body_t *b, uint64_t now_us, imu_sample_t *out)
{
  float q[4] = {b->q[0], b->q[1], b->q[2], b->q[3]};
  uint64_t ahead = now_us > b->t_us ? now_us - b->t_us : 0u;
  if (ahead > IMU_PROPAGATE_MAX_US) {
    ahead = IMU_PROPAGATE_MAX_US;
  }
  propagate(q, b->omega, (float)ahead * 1e-6f);
  const float specific[3] = {b->acc[0] / IMU_GRAVITY_MS2, b->acc[1] / IMU_GRAVITY_MS2,
                             b->acc[2] / IMU_GRAVITY_MS2 + 1.0f};
  to_body(q, specific, out->acc_g);
  for (int i = 0; i < 3; i++) {
    out->gyro_dps[i] = b->omega[i] * RAD_TO_DEG;
  }
}

void imu_synth_sample(imu_synth_t *s, uint64_t now_us, imu_sample_t *out)
{
  if (s->have_body) {
    imu_synth_truth(&s->body, now_us, out);
  } else {
    static const imu_body_t rest = {.q = {1.0f, 0.0f, 0.0f, 0.0f}}; /* read-only: not on the stack */
    imu_synth_truth(&rest, 0u, out);
  }
  if (!s->noise) {
    return;
  }
  const float acc_sigma = IMU_ACC_DENSITY_G * sqrtf(IMU_NOISE_BANDWIDTH_HZ);
  const float gyro_sigma = IMU_GYRO_DENSITY_DPS * sqrtf(IMU_NOISE_BANDWIDTH_HZ);
  for (int i = 0; i < 3; i++) {
    out->acc_g[i] += s->acc_offset_g[i] + acc_sigma * normal(s);
    out->gyro_dps[i] += s->gyro_offset_dps[i] + gyro_sigma * normal(s);
  }
}
