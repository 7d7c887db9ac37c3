/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The Crazyflie app's IMU from the plant: the bench's PLANT_STATE body states
 * (firmware/LINK_FRAMES.md §4) turned into the raw BMI088 counts that Bitcraze's sensors task
 * reads, so its own bias calibration, scaling, airframe alignment and low-pass run on them and the
 * Kalman filter sees what it would see in flight while the drone sits on the desk
 * (docs/crazyflie.md §11). Portable C (no OS, no allocation, no globals, time passed in; all state
 * in imu_plant_t): the unit tests (firmware/crazyflie/app/tests/test_imu_plant.c) and a host build of the app compile it
 * as the Crazyflie does. imu_wrap.c is the on-board glue: the linker's --wrap of the Bosch
 * driver's bmi088_get_gyro_data and bmi088_get_accel_data calls the real chip, then
 * imu_plant_gyro / imu_plant_accel below.
 *
 * Two sides, two tasks:
 *   the link side (the app task): imu_plant_state takes each PLANT_STATE on arrival, stamped with
 *     the DUT's time then (real time: the frame's dt_us is ignored, LINK_FRAMES.md §4);
 *   the sensor side (Bitcraze's sensors task, priority 4, above the app task's 3): imu_plant_gyro
 *     and imu_plant_accel, once per real sample (1 kHz).
 * The link side publishes a state through a sequence counter (odd while it writes); the sensor
 * side copies it only when the counter is even and unchanged across the copy, and otherwise keeps
 * the state it has (the next sample, 1 ms later, takes the new one). Neither side waits or locks.
 *
 * A sample is synthesised while a state has arrived within IMU_PLANT_TIMEOUT_US; otherwise
 * (before the first state, or when the bench has stopped sending) the real chip's sample passes
 * unchanged and the Crazyflie behaves as stock. While the real samples pass, their running mean
 * is kept (a plain mean of the first IMU_PLANT_MEAN_SAMPLES, then forgetting with that time
 * constant, about 0.5 s at 1 kHz): it is the real chip's zero-rate offset and,
 * minus 1 g on z, its zero-g offset on the desk. The synthesised chip takes these as its offsets
 * (in place of imu_synth's drawn ones) each time it starts, so the gyro bias and accelerometer
 * scale the firmware calibrated on the real chip at start-up remain right for the synthesised
 * one. The noise is imu_synth's (the BMI088 data sheet's densities).
 *
 * Counts: imu_synth's sample in physical units times the LSB of the ranges the firmware
 * configures (sensors_bmi088_bmp3xx.c: SENSORS_BMI088_GYRO_FS_CFG = BMI088_GYRO_RANGE_2000_DPS,
 * SENSORS_BMI088_DEG_PER_LSB_CFG = 2 * 2000 / 65536; SENSORS_BMI088_ACCEL_FS_CFG =
 * BMI088_ACCEL_RANGE_24G, SENSORS_BMI088_G_PER_LSB_CFG = 2 * 24 / 65536), rounded to the nearest
 * count and saturated at the int16 range, as the chip saturates. The chip's axes are the body's
 * (x forward, z up): the firmware's airframe alignment (imuPhi/imuTheta/imuPsi, 0 by default on
 * the Crazyflie 2.x) is applied by the firmware afterwards, as to the real chip.
 */
#ifndef IMU_PLANT_H
#define IMU_PLANT_H

#include <stdbool.h>
#include <stdint.h>

#include "imu_synth.h"
#include "linkframe.h"

#define IMU_PLANT_GYRO_LSB_PER_DPS (65536.0f / 4000.0f) /* +-2000 deg/s: 16.384 counts per deg/s */
#define IMU_PLANT_ACC_LSB_PER_G (65536.0f / 48.0f)      /* +-24 g: 1365.33 counts per g */
#define IMU_PLANT_TIMEOUT_US 500000u                    /* no state for 0.5 s: the real chip again */
#define IMU_PLANT_MEAN_SAMPLES 512u                     /* the offsets' mean: its length, samples */

typedef struct {
  float mean[3];      /* counts */
  uint32_t n;         /* samples in the mean, at most IMU_PLANT_MEAN_SAMPLES */
} imu_plant_mean_t;

typedef struct {
  /* The link side (imu_plant_seed, imu_plant_state, imu_plant_link_error). */
  volatile uint32_t seq;   /* states published, times 2; odd while the inbox is written */
  imu_body_t inbox;        /* the latest state, t_us = its arrival */
  uint32_t seed;           /* the synthesiser's noise seed */
  uint32_t states;         /* states taken (log hil.plantStates) */
  uint32_t refused;        /* PLANT_STATE frames refused: malformed on the link, or a zero or
                              non-finite quaternion (log hil.plantRefused) */
  /* The sensor side (imu_plant_gyro, imu_plant_accel). */
  uint32_t taken;          /* seq of the state the synthesiser holds; 0: none yet */
  bool seeded;             /* synth initialised from seed */
  bool synthesising;       /* the latest sample was synthesised */
  imu_body_t staged;       /* the inbox as copied, taken if the counter did not move meanwhile */
  imu_synth_t synth;
  imu_plant_mean_t real_gyro, real_acc;
  uint32_t synth_samples;  /* gyro and accelerometer samples replaced (log hil.imuSynth) */
  uint32_t real_samples;   /* real samples passed unchanged (log hil.imuReal) */
} imu_plant_t;

/* A zero-initialised imu_plant_t is ready: no state, real samples pass. */

/* The synthesiser's noise seed (the link side, before any state: the app uses its radio address). */
void imu_plant_seed(imu_plant_t *p, uint32_t seed);
/* A decoded link message taken at DUT time now_us: a PLANT_STATE with a usable quaternion is the
 * latest state (true); anything else is refused and counted (false). */
bool imu_plant_state(imu_plant_t *p, const link_msg_t *m, uint64_t now_us);
/* A link error the reassembler reported: a PLANT_STATE start it refused as MALFORMED (shorter
 * than its header, or a body_len other than 38) counts as refused. */
void imu_plant_link_error(imu_plant_t *p, const link_err_t *e);
/* One gyro / accelerometer sample at DUT time now_us: raw holds the real chip's counts (x, y, z)
 * and is overwritten with synthesised ones if a state is fresh; true: synthesised. */
bool imu_plant_gyro(imu_plant_t *p, uint64_t now_us, int16_t raw[3]);
bool imu_plant_accel(imu_plant_t *p, uint64_t now_us, int16_t raw[3]);

/* The app's one instance (defined in imu_wrap.c; the link task feeds it, the wrappers read it). */
extern imu_plant_t app_imu;

#endif
