/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cf-sitl's IMU: what the Crazyflie 2.1's BMI088 would report, synthesised from what cf-sitl
 * knows of its own motion, at the firmware's IMU rate (1 kHz, sensors_bmi088_bmp3xx.c), in the
 * units the sensors task hands to the estimator (accelerometer in g, gyro in deg/s, body frame).
 *
 * What it is. cf-sitl does not fly and is not told its true state: the body is taken level with
 * heading 0 (no attitude model: the bench's plant has none), so body frame = world frame.
 *  - Motion: cf-sitl's own model of the bench's plant, a first-order lag (time constant tau_s,
 *    sitl.imuTau, default 0.25 s = the plant's default tau, emulator/neighbours.py SwarmParams)
 *    of the commanded world velocity: the caller passes the velocity setpoint (vz = 0 under an
 *    altitude hold), or zero when it holds still (no setpoint, or a position setpoint: cf-sitl
 *    does not run the plant's position loop). The acceleration over a step is the change of the
 *    modelled velocity over it.
 *  - Accelerometer = (acceleration + gravity e3) / g, plus the BMI088's zero-g offset and white
 *    noise, divided by the firmware's at-rest scale calibration (processAccScale: the mean
 *    magnitude at rest, here |e3 + offset|), then the firmware's 2nd-order low-pass at 30 Hz
 *    (ACCEL_LPF_CUTOFF_FREQ, Bitcraze's lpf2p from filter.c).
 *  - Gyro = 0 plus the residual of the firmware's start-up bias calibration (processGyroBias:
 *    the mean of SENSORS_NBR_OF_BIAS_SAMPLES = 512 samples at rest, so a residual of the sample
 *    noise / sqrt(512)) and white noise, then the 80 Hz low-pass (GYRO_LPF_CUTOFF_FREQ).
 *  - Noise figures (BMI088 data sheet BST-BMI088-DS001, typical values): accelerometer output
 *    noise density 175 ug/sqrt(Hz), zero-g offset +-20 mg (taken as 1 sigma per axis, drawn once
 *    per drone); gyro output noise density 0.014 deg/s/sqrt(Hz). White noise per 1 kHz sample:
 *    density x sqrt(500 Hz). All draws come from the seed (xorshift/splitmix, Box-Muller).
 * What it is not: no attitude, tilt or rotation (gyro truth is 0; the plant has none), no
 * vibration, no temperature drift, no bias random walk, no scale or cross-axis error, and the
 * motion is what cf-sitl commanded, not what the plant did (the take-off climb and the
 * position-loop phases are not seen). The bench switches the formation law on only when its plant
 * engages (fc.formationControl = 1 at the scenario's engage time, hil/dut/configure.py), so there
 * is no velocity setpoint, and no modelled motion, while the plant holds the drone. cf-sitl runs the estimator with quadIsFlying = false (drone.h), so kalman_core
 * uses all three accelerometer axes.
 */
#ifndef SITL_IMU_H
#define SITL_IMU_H

#include <stdbool.h>
#include <stdint.h>

#include "filter.h"
#include "imu_types.h"

#define SITL_IMU_RATE_HZ 1000u
#define SITL_IMU_DEFAULT_TAU_S 0.25f

typedef struct {
  uint64_t rng;               /* splitmix64 state */
  bool has_spare;
  float spare;                /* second Box-Muller normal */
  uint8_t noise;              /* sitl.imuNoise: 1 = BMI088 noise and offsets (default), 0 = exact */
  float tau_s;                /* sitl.imuTau */
  float vel[3];               /* modelled world velocity, m/s */
  float acc_offset_g[3];      /* zero-g offset */
  float acc_scale;            /* the firmware's at-rest scale calibration */
  float gyro_residual_dps[3]; /* residual of the start-up bias calibration */
  lpf2pData acc_lpf[3];
  lpf2pData gyro_lpf[3];
} sitl_imu_t;

/* Offsets drawn from seed; velocity 0. */
void sitl_imu_init(sitl_imu_t *m, uint32_t seed);
/* One sample dt_s after the previous one with the commanded world velocity cmd (m/s): the
 * accelerometer (g) and gyro (deg/s) as the sensors task enqueues them. */
void sitl_imu_sample(sitl_imu_t *m, const float cmd[3], float dt_s, Axis3f *acc, Axis3f *gyro);

#endif
