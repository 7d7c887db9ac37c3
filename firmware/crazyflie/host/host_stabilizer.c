/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The host app's stabilizer: a task at stabilizer.c's priority that, every 1 ms tick
 * (vTaskDelayUntil, as stabilizer.c paces its loop by the sensors' 1 kHz):
 *   - takes one IMU sample of cf-sitl's sensor model (firmware/sitl/bitcraze/imu.h: the BMI088
 *     synthesised from the bench's latest body state by firmware/imu/imu_synth, then the sensors
 *     task's bias calibration, scale and low-passes) and enqueues it as the sensors task does
 *     (estimatorEnqueue of a gyroscope and an acceleration measurement);
 *   - calls Bitcraze's stateEstimator(&state, step), which wakes estimator_kalman.c's kalmanTask
 *     (prediction at 100 Hz from the sub-sampled IMU, an update per queued TDoA measurement) and
 *     copies out its latest state, as stabilizer.c does; the state is the stateEstimate log group
 *     (stabilizer.c's names).
 * No controller, no power distribution, no motors.
 *
 * The body states (PLANT_STATE, firmware/LINK_FRAMES.md §4): the app on a Crazyflie does not take
 * them yet (link_task.c ignores them and does not announce LINK_CAP_PLANT_STATE; its sensors are
 * the real IMU). On the host there is no IMU, so the linker's --wrap adds, without changing the
 * app: __wrap_link_tx_hello_ack announces LINK_CAP_PLANT_STATE in the app's HELLO_ACK, and
 * __wrap_link_rx_feed hands every PLANT_STATE message the app's reassembler yields to the IMU,
 * taken at its arrival (a real-time DUT's time, as cf-sitl takes them in real time); the app then
 * counts it in hil.ignored as before.
 *
 * supervisorIsFlying (supervisor.c decides it from the motors' thrust, which the host has not): as
 * cf-sitl's default rule (firmware/sitl/drone.h, sitl.flying = 2; docs/crazyflie.md §10.2): the
 * latest body state is more than HOST_AIRBORNE_M above the first one and its specific force lies on
 * the body z axis within HOST_THRUST_AXIS_MS2. The other supervisor queries: never armed, never
 * crashed, and requests refused.
 */
#include "host_stabilizer.h"

#include <math.h>
#include <stdbool.h>
#include <string.h>

#include "FreeRTOS.h"
#include "task.h"

#include "config.h"
#include "estimator.h"
#include "log.h"
#include "stabilizer_types.h"
#include "supervisor.h"
#include "system.h"
#include "usec_time.h"

#include "imu.h"
#include "imu_synth.h"
#include "linkframe.h"

#define HOST_AIRBORNE_M 0.05f      /* drone.h's SITL_AIRBORNE_M */
#define HOST_THRUST_AXIS_MS2 0.5f  /* drone.h's SITL_THRUST_AXIS_MS2 */

void __real_link_rx_feed(link_rx_t *rx, const uint8_t *pkt, size_t len, link_rx_result_t *res);
void __wrap_link_rx_feed(link_rx_t *rx, const uint8_t *pkt, size_t len, link_rx_result_t *res);
void __real_link_tx_hello_ack(link_tx_t *tx, uint16_t caps, uint8_t flags, uint8_t radio_id, uint64_t now_us);
void __wrap_link_tx_hello_ack(link_tx_t *tx, uint16_t caps, uint8_t flags, uint8_t radio_id, uint64_t now_us);

static sitl_imu_t imu;         /* written by the link task and this task: in critical sections */
static bool have_start;
static float start_z;
static bool flying;
static uint32_t bodies, bodies_refused;
static state_t state;

void __wrap_link_tx_hello_ack(link_tx_t *tx, uint16_t caps, uint8_t flags, uint8_t radio_id, uint64_t now_us)
{
  __real_link_tx_hello_ack(tx, (uint16_t)(caps | LINK_CAP_PLANT_STATE), flags, radio_id, now_us);
}

void __wrap_link_rx_feed(link_rx_t *rx, const uint8_t *pkt, size_t len, link_rx_result_t *res)
{
  __real_link_rx_feed(rx, pkt, len, res);
  if (!res->has_msg || res->msg.kind != LINK_MSG_PLANT_STATE) {
    return;
  }
  const link_msg_t *m = &res->msg;
  imu_body_t b;
  b.t_us = usecTimestamp();
  memcpy(b.pos, m->pos, sizeof(b.pos));
  memcpy(b.vel, m->vel, sizeof(b.vel));
  memcpy(b.acc, m->acc, sizeof(b.acc));
  memcpy(b.q, m->q, sizeof(b.q));
  memcpy(b.omega, m->omega, sizeof(b.omega));
  taskENTER_CRITICAL();
  if (sitl_imu_body(&imu, &b)) {
    bodies++;
    if (!have_start) {
      have_start = true;
      start_z = b.pos[2];
    }
  } else {
    bodies_refused++;
  }
  taskEXIT_CRITICAL();
}

/* Call inside a critical section. */
static bool is_flying(void)
{
  const imu_body_t *b = &imu.synth.body;
  if (!imu.synth.have_body || !(b->pos[2] > start_z + HOST_AIRBORNE_M)) {
    return false;
  }
  imu_sample_t truth;
  imu_synth_truth(b, b->t_us, &truth);
  const float side = sqrtf(truth.acc_g[0] * truth.acc_g[0] + truth.acc_g[1] * truth.acc_g[1]);
  return side * IMU_GRAVITY_MS2 <= HOST_THRUST_AXIS_MS2;
}

static void stabilizer_task(void *arg)
{
  (void)arg;
  systemWaitStart();
  TickType_t last_wake = xTaskGetTickCount();
  for (stabilizerStep_t step = 1;; step++) {
    vTaskDelayUntil(&last_wake, F2T(RATE_MAIN_LOOP));
    measurement_t gyro = {.type = MeasurementTypeGyroscope};
    measurement_t acc = {.type = MeasurementTypeAcceleration};
    uint64_t now_us = usecTimestamp();
    taskENTER_CRITICAL();
    sitl_imu_sample(&imu, now_us, &acc.data.acceleration.acc, &gyro.data.gyroscope.gyro);
    flying = is_flying();
    taskEXIT_CRITICAL();
    estimatorEnqueue(&gyro);
    estimatorEnqueue(&acc);
    stateEstimator(&state, step);
  }
}

void host_stabilizer_init(uint32_t seed)
{
  sitl_imu_init(&imu, seed);
  xTaskCreate(stabilizer_task, STABILIZER_TASK_NAME, STABILIZER_TASK_STACKSIZE, NULL, STABILIZER_TASK_PRI,
              NULL);
}

/* supervisor.c (two are declared without a prototype in supervisor.h) */
bool supervisorIsArmed(void);
bool supervisorIsCrashed(void);

bool supervisorIsFlying(void)
{
  return flying;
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

LOG_GROUP_START(hostapp)
LOG_ADD(LOG_UINT32, bodies, &bodies)
LOG_ADD(LOG_UINT32, bodiesRefused, &bodies_refused)
LOG_ADD(LOG_UINT8, flying, &flying)
LOG_GROUP_STOP(hostapp)
