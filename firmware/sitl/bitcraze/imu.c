/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The synthesised BMI088 through the sensors task's processing; the model and its sources are in imu.h. */
#include "imu.h"

#include <math.h>
#include <string.h>

#define GYRO_BIAS_SAMPLES 512.0f           /* SENSORS_NBR_OF_BIAS_SAMPLES */
#define ACC_LPF_HZ 30.0f                   /* ACCEL_LPF_CUTOFF_FREQ */
#define GYRO_LPF_HZ 80.0f                  /* GYRO_LPF_CUTOFF_FREQ */
#define RESIDUAL_SEED 0xCA1B4A7Eu          /* a stream of its own for the residuals */

void sitl_imu_init(sitl_imu_t *m, uint32_t seed)
{
  memset(m, 0, sizeof(*m));
  imu_synth_init(&m->synth, seed);
  m->noise = 1u;
  /* The residuals come from a synthesiser of their own, so the sensor's draws are imu_synth's. */
  imu_synth_t draws;
  imu_synth_init(&draws, seed ^ RESIDUAL_SEED);
  const float gyro_sigma = IMU_GYRO_DENSITY_DPS * sqrtf(IMU_NOISE_BANDWIDTH_HZ);
  for (int i = 0; i < 3; i++) {
    m->gyro_residual_dps[i] = gyro_sigma / sqrtf(GYRO_BIAS_SAMPLES) * draws.gyro_offset_dps[i] / IMU_GYRO_OFFSET_DPS;
    lpf2pInit(&m->acc_lpf[i], (float)IMU_RATE_HZ, ACC_LPF_HZ);
    lpf2pInit(&m->gyro_lpf[i], (float)IMU_RATE_HZ, GYRO_LPF_HZ);
  }
  const float *o = m->synth.acc_offset_g;
  m->acc_scale = sqrtf(o[0] * o[0] + o[1] * o[1] + (1.0f + o[2]) * (1.0f + o[2]));
  const float at_rest[3] = {o[0] / m->acc_scale, o[1] / m->acc_scale, (1.0f + o[2]) / m->acc_scale};
  for (int i = 0; i < 3; i++) {
    (void)lpf2pReset(&m->acc_lpf[i], at_rest[i]);
    (void)lpf2pReset(&m->gyro_lpf[i], m->gyro_residual_dps[i]);
  }
}

bool sitl_imu_body(sitl_imu_t *m, const imu_body_t *b)
{
  return imu_synth_set_body(&m->synth, b);
}

void sitl_imu_sample(sitl_imu_t *m, uint64_t now_us, Axis3f *acc, Axis3f *gyro)
{
  imu_sample_t raw;
  const bool noisy = m->noise != 0u;
  imu_synth_set_noise(&m->synth, noisy);
  imu_synth_sample(&m->synth, now_us, &raw);
  for (int i = 0; i < 3; i++) {
    float a = raw.acc_g[i], w = raw.gyro_dps[i];
    if (noisy) {
      a /= m->acc_scale;
      w -= m->synth.gyro_offset_dps[i] - m->gyro_residual_dps[i]; /* the calibration's estimate */
    }
    acc->axis[i] = lpf2pApply(&m->acc_lpf[i], a);
    gyro->axis[i] = lpf2pApply(&m->gyro_lpf[i], w);
  }
}
