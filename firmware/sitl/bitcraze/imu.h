/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cf-sitl's IMU: the BMI088 synthesised from the bench's body states (firmware/imu/imu_synth.h:
 * the PLANT_STATE frames of firmware/LINK_FRAMES.md §4, so the estimator senses the plant's motion,
 * not a guess of cf-sitl's), then what the firmware's sensors task does to each sample before the
 * estimator gets it (sensors_bmi088_bmp3xx.c), at its rate (1 kHz), in its units (accelerometer in
 * g, gyro in deg/s, body frame):
 *  - Gyro: minus the start-up bias calibration (processGyroBias: the mean of
 *    SENSORS_NBR_OF_BIAS_SAMPLES = 512 samples at rest), which leaves a residual of the sample
 *    noise / sqrt(512) (drawn once per drone from the seed), then the 80 Hz 2nd-order low-pass
 *    (GYRO_LPF_CUTOFF_FREQ, Bitcraze's lpf2p from filter.c).
 *  - Accelerometer: divided by the at-rest scale calibration (processAccScale: the mean magnitude
 *    at rest, here |e_z + zero-g offset|), then the 30 Hz low-pass (ACCEL_LPF_CUTOFF_FREQ).
 * The low-passes start settled at rest (the sensors run from before the estimator starts).
 * sitl.imuNoise = 0: the synthesiser's exact truth, no residual (tests).
 * What the synthesiser does not model (vibration, drift, saturation...) is listed in imu_synth.h.
 */
#ifndef SITL_IMU_H
#define SITL_IMU_H

#include <stdbool.h>
#include <stdint.h>

#include "filter.h"
#include "imu_synth.h"
#include "imu_types.h"

typedef struct {
  imu_synth_t synth;          /* the BMI088 */
  uint8_t noise;              /* sitl.imuNoise: 1 = BMI088 noise, offsets and residuals (default), 0 = exact */
  float acc_scale;            /* the firmware's at-rest scale calibration */
  float gyro_residual_dps[3]; /* residual of the start-up bias calibration */
  lpf2pData acc_lpf[3];
  lpf2pData gyro_lpf[3];
} sitl_imu_t;

/* The sensor's offsets and the calibration residuals drawn from seed; no body state yet (level at rest). */
void sitl_imu_init(sitl_imu_t *m, uint32_t seed);
/* The latest body state (false: refused, see imu_synth_set_body). */
bool sitl_imu_body(sitl_imu_t *m, const imu_body_t *b);
/* One sample at DUT time now_us: the accelerometer (g) and gyro (deg/s) as the sensors task
 * enqueues them. */
void sitl_imu_sample(sitl_imu_t *m, uint64_t now_us, Axis3f *acc, Axis3f *gyro);

#endif
