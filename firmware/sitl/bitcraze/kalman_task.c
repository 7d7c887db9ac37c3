/* SPDX-License-Identifier: GPL-3.0-or-later */
/* estimator_kalman.c's task round on Bitcraze's kalman_core; the schedule is in kalman_task.h. */
#include "kalman_task.h"

#include <string.h>

#include "cf_math.h"
#include "kalman_supervisor.h"
#include "mm_tdoa.h"
#include "physicalConstants.h"

void kt_reset(kt_t *k, uint32_t now_ms)
{
  axis3fSubSamplerInit(&k->acc_sub, GRAVITY_MAGNITUDE);
  axis3fSubSamplerInit(&k->gyro_sub, DEG_TO_RAD);
  outlierFilterTdoaReset(&k->outlier);
  kalmanCoreInit(&k->core, &k->params, now_ms);
  kalmanCoreExternalizeState(&k->core, &k->state, &k->acc_latest);
  k->n.resets++;
}

void kt_init(kt_t *k, uint32_t now_ms, bool quad_is_flying)
{
  memset(k, 0, sizeof(*k));
  kalmanCoreDefaultParams(&k->params);
  k->quad_is_flying = quad_is_flying;
  k->next_prediction_ms = now_ms;
  kt_reset(k, now_ms);
  k->n.resets = 0;
}

bool kt_enqueue(kt_t *k, const measurement_t *m)
{
  if (k->count >= KT_QUEUE_SIZE) {
    k->n.queue_full++;
    return false;
  }
  k->queue[(k->head + k->count) % KT_QUEUE_SIZE] = *m;
  k->count++;
  return true;
}

static void update_tdoa(kt_t *k, tdoaMeasurement_t *tdoa, uint32_t now_ms)
{
  static float before[KC_STATE_DIM][KC_STATE_DIM];
  memcpy(before, k->core.P, sizeof(before));
  kalmanCoreUpdateWithTdoa(&k->core, tdoa, now_ms, &k->outlier);
  if (memcmp(before, k->core.P, sizeof(before)) != 0) {
    k->n.tdoa_applied++;
  } else {
    k->n.tdoa_skipped++;
  }
}

/* estimator_kalman.c updateQueuedMeasurements, for the measurement types cf-sitl produces. */
static void update_queued(kt_t *k, uint32_t now_ms)
{
  while (k->count > 0u) {
    measurement_t *m = &k->queue[k->head];
    k->head = (uint8_t)((k->head + 1u) % KT_QUEUE_SIZE);
    k->count--;
    switch (m->type) {
      case MeasurementTypeTDOA:
        update_tdoa(k, &m->data.tdoa, now_ms);
        break;
      case MeasurementTypeGyroscope:
        axis3fSubSamplerAccumulate(&k->gyro_sub, &m->data.gyroscope.gyro);
        k->gyro_latest = m->data.gyroscope.gyro;
        break;
      case MeasurementTypeAcceleration:
        axis3fSubSamplerAccumulate(&k->acc_sub, &m->data.acceleration.acc);
        k->acc_latest = m->data.acceleration.acc;
        break;
      default:
        break;
    }
  }
}

void kt_round(kt_t *k, uint32_t now_ms)
{
  k->n.rounds++;
  if (k->reset_requested) {
    kt_reset(k, now_ms);
    k->reset_requested = false;
  }
  if (now_ms >= k->next_prediction_ms) {
    axis3fSubSamplerFinalize(&k->acc_sub);
    axis3fSubSamplerFinalize(&k->gyro_sub);
    kalmanCorePredict(&k->core, &k->params, &k->acc_sub.subSample, &k->gyro_sub.subSample, now_ms,
                      k->quad_is_flying);
    k->next_prediction_ms = now_ms + KT_PREDICT_INTERVAL_MS;
    k->n.predictions++;
  }
  kalmanCoreAddProcessNoise(&k->core, &k->params, now_ms);
  update_queued(k, now_ms);
  (void)kalmanCoreFinalize(&k->core);
  if (!kalmanSupervisorIsStateWithinBounds(&k->core)) {
    k->reset_requested = true;
  }
  kalmanCoreExternalizeState(&k->core, &k->state, &k->acc_latest);
}
