/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The BMI088 the sensors task reads, synthesised from the bench's body states (imu_plant.h).
 *
 * How: the linker's --wrap of the Bosch driver's bmi088_get_gyro_data and bmi088_get_accel_data
 * (defined in src/drivers/bosch/src/bmi088_gyro.c / bmi088_accel.c). Their callers in
 * sensors_bmi088_bmp3xx.c (another translation unit: sensorsTask's sensorsGyroGet and
 * sensorsAccelGet, sensorsDeviceInit's first reads, gyroSelftest's non-zero check) reach the
 * functions below. Each reads the real chip first (the same bus traffic and timing as stock, and
 * the driver's own result), then, if the read succeeded and a body state is fresh, replaces the
 * counts with synthesised ones. Before the first PLANT_STATE, and 0.5 s after the last, the real
 * counts pass unchanged. The BMI088 self-tests do not come here: bmi088_perform_gyro_selftest
 * reads the self-test register only, and bmi088_perform_accel_selftest calls
 * bmi088_get_accel_data inside bmi088_accel.c, which --wrap does not see (a definition in the same
 * object); tests/firmware/test_cf_app.py checks both in the linked images. gyroSelftest's read
 * and sensorsDeviceInit's run at start-up, before the app task and so before any state: real.
 * Time is usecTimestamp(), the clock the link task stamps each state with on arrival.
 * The synthesiser runs on the sensors task's stack (2 x configMINIMAL_STACK_SIZE = 300 words):
 * its high-water mark is logged as hil.sensStackFree; FreeRTOS's stack-overflow check
 * (configCHECK_FOR_STACK_OVERFLOW 1) stays on.
 */
#include <stdint.h>

#include "FreeRTOS.h"
#include "task.h"

#include "bmi088.h"
#include "usec_time.h"

#include "app_counters.h"
#include "imu_plant.h"

#define STACK_CHECK_EVERY 1024u /* synthesised samples */

imu_plant_t app_imu;

uint16_t __real_bmi088_get_gyro_data(struct bmi088_sensor_data *gyro, struct bmi088_dev *dev);
uint16_t __real_bmi088_get_accel_data(struct bmi088_sensor_data *accel, struct bmi088_dev *dev);
uint16_t __wrap_bmi088_get_gyro_data(struct bmi088_sensor_data *gyro, struct bmi088_dev *dev);
uint16_t __wrap_bmi088_get_accel_data(struct bmi088_sensor_data *accel, struct bmi088_dev *dev);

typedef bool (*imu_plant_fn)(imu_plant_t *p, uint64_t now_us, int16_t raw[3]);

/* Synthesised samples come from the sensors task only (the self-test's reads come before any
 * state), so its stack's high-water mark, with the synthesiser's calls on it, is measured here. */
static void replace(struct bmi088_sensor_data *d, imu_plant_fn fn)
{
  int16_t raw[3] = {d->x, d->y, d->z};
  if (fn(&app_imu, usecTimestamp(), raw)) {
    d->x = raw[0];
    d->y = raw[1];
    d->z = raw[2];
    if (app_imu.synth_samples % STACK_CHECK_EVERY == 1u) {
      app_n.sensors_stack_free = (uint32_t)uxTaskGetStackHighWaterMark(NULL);
    }
  }
}

uint16_t __wrap_bmi088_get_gyro_data(struct bmi088_sensor_data *gyro, struct bmi088_dev *dev)
{
  const uint16_t rslt = __real_bmi088_get_gyro_data(gyro, dev);
  if (rslt == BMI088_OK) {
    replace(gyro, imu_plant_gyro);
  }
  return rslt;
}

uint16_t __wrap_bmi088_get_accel_data(struct bmi088_sensor_data *accel, struct bmi088_dev *dev)
{
  const uint16_t rslt = __real_bmi088_get_accel_data(accel, dev);
  if (rslt == BMI088_OK) {
    replace(accel, imu_plant_accel);
  }
  return rslt;
}
