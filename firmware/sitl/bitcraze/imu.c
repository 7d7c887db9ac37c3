/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The synthetic BMI088; the model and its sources are in imu.h. */
#include "imu.h"

#include <math.h>
#include <string.h>

#define G_MS2 9.81f                        /* GRAVITY_MAGNITUDE */
#define ACC_DENSITY_G 175e-6f              /* g / sqrt(Hz) */
#define ACC_OFFSET_G 0.020f                /* g */
#define GYRO_DENSITY_DPS 0.014f            /* deg/s / sqrt(Hz) */
#define NOISE_BANDWIDTH_HZ 500.0f          /* Nyquist of the 1 kHz samples */
#define GYRO_BIAS_SAMPLES 512.0f           /* SENSORS_NBR_OF_BIAS_SAMPLES */
#define ACC_LPF_HZ 30.0f                   /* ACCEL_LPF_CUTOFF_FREQ */
#define GYRO_LPF_HZ 80.0f                  /* GYRO_LPF_CUTOFF_FREQ */
#define TWO_PI 6.2831853f

static uint64_t next_u64(sitl_imu_t *m)
{
  uint64_t z = (m->rng += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/* Uniform in (0, 1]. */
static float uniform(sitl_imu_t *m)
{
  return ((float)(next_u64(m) >> 40) + 1.0f) / 16777216.0f;
}

static float normal(sitl_imu_t *m)
{
  if (m->has_spare) {
    m->has_spare = false;
    return m->spare;
  }
  const float r = sqrtf(-2.0f * logf(uniform(m)));
  const float a = TWO_PI * uniform(m);
  m->spare = r * sinf(a);
  m->has_spare = true;
  return r * cosf(a);
}

void sitl_imu_init(sitl_imu_t *m, uint32_t seed)
{
  memset(m, 0, sizeof(*m));
  m->rng = 0x5EED1AB5ull ^ ((uint64_t)seed << 32);
  m->noise = 1u;
  m->tau_s = SITL_IMU_DEFAULT_TAU_S;
  const float gyro_sigma = GYRO_DENSITY_DPS * sqrtf(NOISE_BANDWIDTH_HZ);
  for (int i = 0; i < 3; i++) {
    m->acc_offset_g[i] = ACC_OFFSET_G * normal(m);
    m->gyro_residual_dps[i] = gyro_sigma / sqrtf(GYRO_BIAS_SAMPLES) * normal(m);
    lpf2pInit(&m->acc_lpf[i], (float)SITL_IMU_RATE_HZ, ACC_LPF_HZ);
    lpf2pInit(&m->gyro_lpf[i], (float)SITL_IMU_RATE_HZ, GYRO_LPF_HZ);
  }
  const float ox = m->acc_offset_g[0];
  const float oy = m->acc_offset_g[1];
  const float oz = 1.0f + m->acc_offset_g[2];
  m->acc_scale = sqrtf(ox * ox + oy * oy + oz * oz);
  /* The sensors have run since before the estimator started: the low-passes are settled at rest. */
  const float at_rest[3] = {ox / m->acc_scale, oy / m->acc_scale, oz / m->acc_scale};
  for (int i = 0; i < 3; i++) {
    (void)lpf2pReset(&m->acc_lpf[i], at_rest[i]);
    (void)lpf2pReset(&m->gyro_lpf[i], m->gyro_residual_dps[i]);
  }
}

void sitl_imu_sample(sitl_imu_t *m, const float cmd[3], float dt_s, Axis3f *acc, Axis3f *gyro)
{
  const float decay = m->tau_s > 0.0f ? expf(-dt_s / m->tau_s) : 0.0f;
  const float acc_sigma = m->noise != 0u ? ACC_DENSITY_G * sqrtf(NOISE_BANDWIDTH_HZ) : 0.0f;
  const float gyro_sigma = m->noise != 0u ? GYRO_DENSITY_DPS * sqrtf(NOISE_BANDWIDTH_HZ) : 0.0f;
  for (int i = 0; i < 3; i++) {
    const float v = cmd[i] + (m->vel[i] - cmd[i]) * decay;
    const float a = dt_s > 0.0f ? (v - m->vel[i]) / dt_s : 0.0f;
    m->vel[i] = v;
    float specific = a / G_MS2 + (i == 2 ? 1.0f : 0.0f);
    float rate = 0.0f;
    if (m->noise != 0u) {
      specific = (specific + m->acc_offset_g[i] + acc_sigma * normal(m)) / m->acc_scale;
      rate = m->gyro_residual_dps[i] + gyro_sigma * normal(m);
    }
    acc->axis[i] = lpf2pApply(&m->acc_lpf[i], specific);
    gyro->axis[i] = lpf2pApply(&m->gyro_lpf[i], rate);
  }
}
