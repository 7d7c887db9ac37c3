/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The host app's stabilizer: a task at stabilizer.c's priority that, every 1 ms tick
 * (vTaskDelayUntil, as stabilizer.c paces its loop by the sensors' 1 kHz), does what the sensors
 * task and stabilizer.c do for the estimator on a Crazyflie:
 *   - the BMI088 sample: the app's own IMU from the plant (imu_plant.c's sensor side, the code
 *     imu_wrap.c runs in the sensors task on a Crazyflie, docs/crazyflie.md §11) replaces the
 *     counts of a host "chip" that reads a level body at rest without noise (gyro 0, accelerometer
 *     1 g on z), with counts synthesised from the latest PLANT_STATE, which the app's link task
 *     hands to imu_plant as on a Crazyflie;
 *   - what the sensors task does next (sensors_bmi088_bmp3xx.c): counts to deg/s and g at the
 *     configured ranges, minus the gyro bias and divided by the accelerometer scale its start-up
 *     calibration measures on the chip at rest (0, and the rest reading's magnitude), then the
 *     80 Hz and 30 Hz low-passes (Bitcraze's lpf2p), enqueued with estimatorEnqueue;
 *   - stateEstimator(&state, step), which wakes estimator_kalman.c's kalmanTask (prediction at
 *     100 Hz from the sub-sampled IMU, an update per queued TDoA measurement) and copies out its
 *     latest state, as stabilizer.c does; the state is the stateEstimate log group (stabilizer.c's
 *     names).
 * No controller, no power distribution, no motors. supervisorIsFlying is false, as on a Crazyflie
 * on the desk whose motors never start (docs/crazyflie.md §11, "Not modelled": the Kalman filter
 * runs its ground model); never armed, never crashed, requests refused.
 * Not done here: the sensors task's airframe alignment (0 on the Crazyflie 2.x) and its
 * hil.sensStackFree (the app's imu_wrap.c measures it on a Crazyflie; 0 on the host).
 */
#include "host_stabilizer.h"

#include <stdbool.h>

#include "FreeRTOS.h"
#include "task.h"

#include "config.h"
#include "estimator.h"
#include "filter.h"
#include "log.h"
#include "stabilizer_types.h"
#include "supervisor.h"
#include "system.h"
#include "usec_time.h"

#include "imu_plant.h"

#define ACC_LPF_HZ 30.0f  /* ACCEL_LPF_CUTOFF_FREQ */
#define GYRO_LPF_HZ 80.0f /* GYRO_LPF_CUTOFF_FREQ */
#define REST_ACC_Z 1365   /* a level body at rest: 1 g in counts (docs/crazyflie.md §11) */

imu_plant_t app_imu; /* imu_wrap.c's instance on a Crazyflie: the link task feeds it */

static lpf2pData acc_lpf[3], gyro_lpf[3];
static float acc_scale;
static state_t state;

static void stabilizer_task(void *arg)
{
  (void)arg;
  systemWaitStart();
  TickType_t last_wake = xTaskGetTickCount();
  for (stabilizerStep_t step = 1;; step++) {
    vTaskDelayUntil(&last_wake, F2T(RATE_MAIN_LOOP));
    int16_t gyro_raw[3] = {0, 0, 0};
    int16_t acc_raw[3] = {0, 0, REST_ACC_Z};
    const uint64_t now_us = usecTimestamp();
    (void)imu_plant_gyro(&app_imu, now_us, gyro_raw);
    (void)imu_plant_accel(&app_imu, now_us, acc_raw);
    measurement_t gyro = {.type = MeasurementTypeGyroscope};
    measurement_t acc = {.type = MeasurementTypeAcceleration};
    for (int i = 0; i < 3; i++) {
      gyro.data.gyroscope.gyro.axis[i] = lpf2pApply(&gyro_lpf[i], (float)gyro_raw[i] / IMU_PLANT_GYRO_LSB_PER_DPS);
      acc.data.acceleration.acc.axis[i] =
          lpf2pApply(&acc_lpf[i], (float)acc_raw[i] / IMU_PLANT_ACC_LSB_PER_G / acc_scale);
    }
    estimatorEnqueue(&gyro);
    estimatorEnqueue(&acc);
    stateEstimator(&state, step);
  }
}

void host_stabilizer_init(void)
{
  acc_scale = (float)REST_ACC_Z / IMU_PLANT_ACC_LSB_PER_G;
  for (int i = 0; i < 3; i++) {
    lpf2pInit(&acc_lpf[i], (float)IMU_RATE_HZ, ACC_LPF_HZ);
    lpf2pInit(&gyro_lpf[i], (float)IMU_RATE_HZ, GYRO_LPF_HZ);
    (void)lpf2pReset(&gyro_lpf[i], 0.0f);
  }
  (void)lpf2pReset(&acc_lpf[0], 0.0f);
  (void)lpf2pReset(&acc_lpf[1], 0.0f);
  (void)lpf2pReset(&acc_lpf[2], 1.0f);
  xTaskCreate(stabilizer_task, STABILIZER_TASK_NAME, STABILIZER_TASK_STACKSIZE, NULL, STABILIZER_TASK_PRI,
              NULL);
}

/* supervisor.c (two are declared without a prototype in supervisor.h) */
bool supervisorIsArmed(void);
bool supervisorIsCrashed(void);

bool supervisorIsFlying(void)
{
  return false;
}

bool supervisorIsArmed(void)
{
  return false;
}

bool supervisorIsCrashed(void)
{
  return false;
}

bool supervisorRequestArming(const bool doArm)
{
  (void)doArm;
  return false;
}

bool supervisorRequestCrashRecovery(const bool doRecover)
{
  (void)doRecover;
  return false;
}

/* stabilizer.c's names. */
LOG_GROUP_START(stateEstimate)
LOG_ADD(LOG_FLOAT, x, &state.position.x)
LOG_ADD(LOG_FLOAT, y, &state.position.y)
LOG_ADD(LOG_FLOAT, z, &state.position.z)
LOG_ADD(LOG_FLOAT, vx, &state.velocity.x)
LOG_ADD(LOG_FLOAT, vy, &state.velocity.y)
LOG_ADD(LOG_FLOAT, vz, &state.velocity.z)
LOG_ADD(LOG_FLOAT, roll, &state.attitude.roll)
LOG_ADD(LOG_FLOAT, pitch, &state.attitude.pitch)
LOG_ADD(LOG_FLOAT, yaw, &state.attitude.yaw)
LOG_ADD(LOG_FLOAT, qx, &state.attitudeQuaternion.x)
LOG_ADD(LOG_FLOAT, qy, &state.attitudeQuaternion.y)
LOG_ADD(LOG_FLOAT, qz, &state.attitudeQuaternion.z)
LOG_ADD(LOG_FLOAT, qw, &state.attitudeQuaternion.w)
LOG_GROUP_STOP(stateEstimate)
