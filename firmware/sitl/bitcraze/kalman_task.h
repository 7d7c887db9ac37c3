/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * crazyflie-firmware's Kalman estimator task (src/modules/src/estimator/estimator_kalman.c,
 * kalmanTask and updateQueuedMeasurements) on cf-sitl's virtual clock, around Bitcraze's own
 * kalman_core, mm_tdoa, outlierFilterTdoa, axis3fSubSampler and kalman_supervisor (compiled from
 * the pinned tree, bitcraze.mk), with the firmware's default parameters (kalmanCoreDefaultParams).
 *
 * The firmware runs one round of the task per stabilizer loop (RATE_MAIN_LOOP, 1 kHz); the caller
 * calls kt_round once per millisecond tick (now_ms). One round, in estimator_kalman.c's order:
 *   1. a requested reset (kalman.resetEstimation, or the supervisor's last verdict) re-initialises
 *      the estimator (estimatorKalmanInit: sub-samplers, outlier filter, kalmanCoreInit at now);
 *   2. at 100 Hz (now >= the next prediction time, then next = now + 10 ms) the sub-samplers are
 *      finalised and kalmanCorePredict runs on the accumulated IMU (accelerometer in g x
 *      GRAVITY_MAGNITUDE, gyro in deg/s x DEG_TO_RAD), with quad_is_flying (supervisorIsFlying);
 *   3. kalmanCoreAddProcessNoise every round;
 *   4. the measurement queue is emptied in order: a TDoA measurement is applied at once
 *      (kalmanCoreUpdateWithTdoa with the integrator outlier filter), gyro and accelerometer
 *      samples are accumulated for the next prediction and kept as the latest;
 *   5. kalmanCoreFinalize; kalmanSupervisorIsStateWithinBounds (false: reset at the next round);
 *   6. kalmanCoreExternalizeState into state (position, world-frame velocity, attitude).
 * The queue is the firmware's measurement queue: 20 entries (estimator.c MEASUREMENTS_QUEUE_SIZE),
 * a measurement that finds it full is dropped (xQueueSend with no wait).
 *
 * Whether a TDoA update was applied is not returned by kalmanCoreUpdateWithTdoa: an applied scalar
 * update always changes the covariance (P is positive definite, so P h' != 0 for h != 0), a
 * skipped one (outlier filter, estimate on an anchor) leaves it untouched, so the covariance is
 * compared before and after.
 */
#ifndef SITL_KALMAN_TASK_H
#define SITL_KALMAN_TASK_H

#include <stdbool.h>
#include <stdint.h>

#include "axis3fSubSampler.h"
#include "estimator.h"
#include "kalman_core.h"
#include "outlierFilterTdoa.h"

#define KT_QUEUE_SIZE 20u            /* estimator.c MEASUREMENTS_QUEUE_SIZE */
#define KT_PREDICT_INTERVAL_MS 10u   /* estimator_kalman.c PREDICTION_UPDATE_INTERVAL_MS (100 Hz) */

typedef struct {
  uint32_t rounds;        /* task rounds */
  uint32_t predictions;   /* kalmanCorePredict calls (kalman.rtPred's count) */
  uint32_t tdoa_applied;  /* TDoA updates applied */
  uint32_t tdoa_skipped;  /* TDoA measurements the update skipped (outlier filter, degenerate) */
  uint32_t queue_full;    /* measurements dropped on a full queue */
  uint32_t resets;        /* estimator re-initialisations (requested or by the supervisor) */
} kt_counters_t;

typedef struct {
  kalmanCoreData_t core;
  kalmanCoreParams_t params;         /* kalman.initialX/Y/Z live here, as in the firmware */
  OutlierFilterTdoaState_t outlier;
  Axis3fSubSampler_t acc_sub;
  Axis3fSubSampler_t gyro_sub;
  Axis3f acc_latest;
  Axis3f gyro_latest;
  bool reset_requested;              /* estimator_kalman.c resetEstimation */
  bool quad_is_flying;               /* supervisorIsFlying() */
  uint32_t next_prediction_ms;
  measurement_t queue[KT_QUEUE_SIZE];
  uint8_t head;
  uint8_t count;
  state_t state;                     /* the externalised state */
  kt_counters_t n;
} kt_t;

/* Default parameters, then the task's start at now_ms (estimatorKalmanInit, first prediction due
 * at once); quad_is_flying is what supervisorIsFlying() says (the caller updates k->quad_is_flying
 * before a round when the verdict changes; drone.h decides it from the body state). */
void kt_init(kt_t *k, uint32_t now_ms, bool quad_is_flying);
/* estimatorKalmanInit at now_ms with the current parameters, the state externalised at once. */
void kt_reset(kt_t *k, uint32_t now_ms);
/* estimatorEnqueue; false (and counted) when the queue is full. */
bool kt_enqueue(kt_t *k, const measurement_t *m);
/* One round of the task at now_ms (see above). */
void kt_round(kt_t *k, uint32_t now_ms);

#endif
