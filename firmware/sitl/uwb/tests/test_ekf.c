/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Bitcraze's Kalman estimator as cf-sitl runs it (bitcraze/kalman_task.h: kalman_core, mm_tdoa,
 * the integrator outlier filter, estimator_kalman.c's round) and the synthetic IMU (imu.h). */
#include <string.h>

#include "check.h"
#include "imu.h"
#include "kalman_task.h"
#include "mm_tdoa.h"
#include "outlierFilterTdoa.h"
#include "physicalConstants.h"

static const float cage[8][3] = {
  {0.0f, 0.0f, 0.0f}, {4.0f, 0.0f, 0.0f}, {4.0f, 3.5f, 0.0f}, {0.0f, 3.5f, 0.0f},
  {0.0f, 0.0f, 3.0f}, {4.0f, 0.0f, 3.0f}, {4.0f, 3.5f, 3.0f}, {0.0f, 3.5f, 3.0f},
};

static double dist3(const float a[3], const float b[3]) {
  const double dx = (double)a[0] - (double)b[0];
  const double dy = (double)a[1] - (double)b[1];
  const double dz = (double)a[2] - (double)b[2];
  return sqrt(dx * dx + dy * dy + dz * dz);
}

static void set_point(point_t *p, const float v[3]) {
  p->x = v[0];
  p->y = v[1];
  p->z = v[2];
}

/* A noise-free measurement of the point t from anchors ar, an. */
static tdoaMeasurement_t meas_of(const float t[3], int ar, int an) {
  tdoaMeasurement_t m;
  memset(&m, 0, sizeof m);
  m.anchorIds[0] = (uint8_t)ar;
  m.anchorIds[1] = (uint8_t)an;
  set_point(&m.anchorPositions[0], cage[ar]);
  set_point(&m.anchorPositions[1], cage[an]);
  m.distanceDiff = (float)(dist3(t, cage[an]) - dist3(t, cage[ar]));
  m.stdDev = 0.15f;
  return m;
}

static void position(const kt_t *k, float pos[3]) {
  pos[0] = k->state.position.x;
  pos[1] = k->state.position.y;
  pos[2] = k->state.position.z;
}

static bool state_is_finite(const kalmanCoreData_t *c) {
  for (int i = 0; i < KC_STATE_DIM; i++) {
    if (!isfinite(c->S[i])) {
      return false;
    }
    for (int j = 0; j < KC_STATE_DIM; j++) {
      if (!isfinite(c->P[i][j])) {
        return false;
      }
    }
  }
  return true;
}

/* The IMU of a level body at rest or in uniform motion, as the sensors task enqueues it. */
static void enqueue_still_imu(kt_t *k) {
  measurement_t gyro = {.type = MeasurementTypeGyroscope};
  measurement_t acc = {.type = MeasurementTypeAcceleration};
  acc.data.acceleration.acc.z = 1.0f;
  CHECK(kt_enqueue(k, &gyro));
  CHECK(kt_enqueue(k, &acc));
}

static void enqueue_tdoa(kt_t *k, const tdoaMeasurement_t *m) {
  measurement_t q = {.type = MeasurementTypeTDOA};
  q.data.tdoa = *m;
  CHECK(kt_enqueue(k, &q));
}

static void start_at(kt_t *k, const float start[3]) {
  kt_init(k, 0, true);
  k->params.initialX = start[0];
  k->params.initialY = start[1];
  k->params.initialZ = start[2];
  kt_reset(k, 0);
}

/* A static point, a measurement of a cycling anchor pair about every 2.5 ms (400/s), 5 s. */
static void test_converges_static(void) {
  const float truth[3] = {1.3f, 2.1f, 0.9f};
  const float start[3] = {2.0f, 1.75f, 1.5f};
  static kt_t k;
  start_at(&k, start);
  int sent = 0;
  for (uint32_t ms = 1; ms <= 5000; ms++) {
    enqueue_still_imu(&k);
    if (ms % 5u == 0u || ms % 5u == 3u) {
      const int ar = sent % 8;
      const int an = (sent / 8 + 1 + ar) % 8;
      sent++;
      if (ar != an) {
        const tdoaMeasurement_t m = meas_of(truth, ar, an);
        enqueue_tdoa(&k, &m);
      }
    }
    kt_round(&k, ms);
  }
  float pos[3];
  position(&k, pos);
  const double err = dist3(pos, truth);
  const velocity_t *v = &k.state.velocity;
  printf("  static point: %u updates applied, %u skipped, final error %.3f mm, |v| %.4f m/s\n",
         k.n.tdoa_applied, k.n.tdoa_skipped, err * 1000.0,
         sqrt((double)(v->x * v->x + v->y * v->y + v->z * v->z)));
  CHECK(err < 0.005);
  CHECK(fabsf(v->x) < 0.01f && fabsf(v->y) < 0.01f && fabsf(v->z) < 0.01f);
  CHECK(state_is_finite(&k.core));
  CHECK(!k.outlier.isFilterOpen);          /* converged: the filter closed */
  CHECK(k.n.tdoa_applied > 1600);
  CHECK_EQ(k.n.predictions, 500);          /* 100 Hz */
  CHECK_EQ(k.n.rounds, 5000);
  CHECK_EQ(k.n.queue_full, 0);
}

/* Feed one sample with error e (in std devs) dt_ms after the previous one. */
static bool feed(OutlierFilterTdoaState_t *f, const tdoaMeasurement_t *m, float e, uint32_t *now,
                 uint32_t dt_ms) {
  *now += dt_ms;
  return outlierFilterTdoaValidateIntegrator(f, m, e * m->stdDev, *now);
}

static void test_outlier_thresholds(void) {
  OutlierFilterTdoaState_t f;
  outlierFilterTdoaReset(&f);
  const float truth[3] = {1.0f, 1.0f, 1.0f};
  const tdoaMeasurement_t m = meas_of(truth, 0, 6);
  uint32_t now = 5000;
  /* Open: everything passes. Good samples (|e| < 2 sd) add dt, capped at 30 ms per sample. */
  CHECK(f.isFilterOpen);
  for (int i = 0; i < 9; i++) {
    CHECK(feed(&f, &m, 1.9f, &now, 50));
  }
  CHECK_NEAR(f.integrator, 270.0, 0.0);
  CHECK(f.isFilterOpen);                           /* closes only above 270 */
  CHECK(feed(&f, &m, 10.0f, &now, 1));             /* open: even a bad one passes ... */
  CHECK_NEAR(f.integrator, 269.0, 0.0);            /* ... and lowers the integrator */
  CHECK(feed(&f, &m, 0.0f, &now, 2));
  CHECK_NEAR(f.integrator, 271.0, 0.0);
  CHECK(!f.isFilterOpen);                          /* > 270: closed */
  CHECK(feed(&f, &m, 1.99f, &now, 30));            /* just inside the 2 sd trigger: rises */
  CHECK(feed(&f, &m, 0.0f, &now, 30));
  CHECK_NEAR(f.integrator, 300.0, 0.0);            /* capped */
  /* Closed: |e| < 2.5 sd passes; >= 2 sd lowers the integrator. */
  CHECK(feed(&f, &m, -2.01f, &now, 10));
  CHECK_NEAR(f.integrator, 290.0, 0.0);
  CHECK(feed(&f, &m, 2.49f, &now, 10));
  CHECK(!feed(&f, &m, 2.51f, &now, 10));
  CHECK(!feed(&f, &m, -2.51f, &now, 10));
  CHECK_NEAR(f.integrator, 260.0, 0.0);
  /* Down to exactly 30: still closed; below 30: reopens (that sample itself is still judged
   * by the closed rule). */
  for (int i = 0; i < 7; i++) {
    CHECK(!feed(&f, &m, 5.0f, &now, 30));
  }
  CHECK(!feed(&f, &m, 5.0f, &now, 20));
  CHECK_NEAR(f.integrator, 30.0, 0.0);
  CHECK(!f.isFilterOpen);
  CHECK(!feed(&f, &m, 5.0f, &now, 1));
  CHECK_NEAR(f.integrator, 29.0, 0.0);
  CHECK(f.isFilterOpen);
  CHECK(feed(&f, &m, 5.0f, &now, 30));
  CHECK_NEAR(f.integrator, 0.0, 0.0);              /* floored */
  /* Physically impossible (|dd| >= baseline): dropped without touching integrator or time. */
  const uint32_t last = f.latestUpdateMs;
  tdoaMeasurement_t bad = m;
  bad.distanceDiff = -1.01f * (float)dist3(cage[0], cage[6]);
  CHECK(!feed(&f, &bad, 0.0f, &now, 30));
  CHECK_EQ(f.latestUpdateMs, last);
  CHECK_NEAR(f.integrator, 0.0, 0.0);
  /* The uint32 ms clock may wrap: dt is taken modulo 2^32. */
  outlierFilterTdoaReset(&f);
  f.latestUpdateMs = UINT32_MAX - 5u;
  CHECK(outlierFilterTdoaValidateIntegrator(&f, &m, 0.0f, 4u));
  CHECK_NEAR(f.integrator, 10.0, 0.0);
}

/* One update against the textbook form: P' = P - P h^T h P / (h P h^T + r), x' = x + K e. */
static void test_single_update(void) {
  const float start[3] = {1.0f, 1.2f, 0.8f};
  const float truth[3] = {1.1f, 1.0f, 0.9f};
  static kalmanCoreData_t c;
  kalmanCoreParams_t params;
  kalmanCoreDefaultParams(&params);
  params.stdDevInitialPosition_xy = 0.5f;   /* inside the covariance bounds (100) */
  params.stdDevInitialPosition_z = 0.5f;
  params.initialX = start[0];
  params.initialY = start[1];
  params.initialZ = start[2];
  kalmanCoreInit(&c, &params, 0);
  CHECK_NEAR(c.P[KC_STATE_X][KC_STATE_X], 0.25, 1e-7);
  CHECK_NEAR(c.P[KC_STATE_PX][KC_STATE_PX], 1e-4, 1e-10);
  Axis3f acc = {.z = GRAVITY_MAGNITUDE};
  Axis3f gyro = {.x = 0.0f};
  kalmanCorePredict(&c, &params, &acc, &gyro, 100, true);  /* couples position and velocity */
  kalmanCoreAddProcessNoise(&c, &params, 100);
  static kalmanCoreData_t prior;
  prior = c;
  tdoaMeasurement_t m = meas_of(truth, 1, 6);
  OutlierFilterTdoaState_t of;
  outlierFilterTdoaReset(&of);
  kalmanCoreUpdateWithTdoa(&c, &m, 100, &of);
  double h[KC_STATE_DIM] = {0.0};
  const float x0[3] = {prior.S[KC_STATE_X], prior.S[KC_STATE_Y], prior.S[KC_STATE_Z]};
  const float a1[3] = {m.anchorPositions[1].x, m.anchorPositions[1].y, m.anchorPositions[1].z};
  const float a0[3] = {m.anchorPositions[0].x, m.anchorPositions[0].y, m.anchorPositions[0].z};
  const double d1 = dist3(x0, a1);
  const double d0 = dist3(x0, a0);
  for (int i = 0; i < 3; i++) {
    h[i] = ((double)x0[i] - (double)a1[i]) / d1 - ((double)x0[i] - (double)a0[i]) / d0;
  }
  double ph[KC_STATE_DIM] = {0.0};
  double s = 0.15 * 0.15;
  for (int i = 0; i < KC_STATE_DIM; i++) {
    for (int j = 0; j < KC_STATE_DIM; j++) {
      ph[i] += (double)prior.P[i][j] * h[j];
    }
    s += h[i] * ph[i];
  }
  const double error = (double)m.distanceDiff - (d1 - d0);
  for (int i = 0; i < KC_STATE_DIM; i++) {
    CHECK_NEAR(c.S[i], (double)prior.S[i] + ph[i] / s * error, 1e-6);
    for (int j = 0; j < KC_STATE_DIM; j++) {
      CHECK_NEAR(c.P[i][j], (double)prior.P[i][j] - ph[i] * ph[j] / s, 1e-6);
    }
  }
}

/* Updates kalman_core skips: coincident anchors (the outlier filter drops |dd| >= baseline) and
 * the estimate exactly on an anchor (d0 or d1 = 0). The state is left untouched and finite. */
static void test_degenerate_geometry(void) {
  static kt_t k;
  const float start[3] = {1.0f, 1.0f, 1.0f};
  start_at(&k, start);
  kt_round(&k, 1);
  tdoaMeasurement_t m = meas_of(start, 2, 2);
  enqueue_tdoa(&k, &m);
  kt_round(&k, 2);
  CHECK_EQ(k.n.tdoa_applied, 0);
  CHECK_EQ(k.n.tdoa_skipped, 1);
  start_at(&k, cage[1]);
  kt_round(&k, 1);
  m = meas_of(cage[1], 0, 1);
  enqueue_tdoa(&k, &m);
  m = meas_of(cage[1], 1, 0);
  enqueue_tdoa(&k, &m);
  kt_round(&k, 2);
  CHECK_EQ(k.n.tdoa_skipped, 2);
  CHECK(state_is_finite(&k.core));
}

/* estimator_kalman.c's schedule: 100 Hz predictions, a 20-entry queue, resets. */
static void test_schedule(void) {
  static kt_t k;
  const float origin[3] = {0.5f, 0.5f, 1.0f};
  start_at(&k, origin);
  for (uint32_t ms = 1; ms <= 1000; ms++) {
    enqueue_still_imu(&k);
    kt_round(&k, ms);
  }
  CHECK_EQ(k.n.predictions, 100);  /* at 1, 11, ..., 991 ms */
  CHECK_EQ(k.core.lastPredictionMs, 991);
  /* At rest with an exact IMU the state stays put (but for z: the first prediction, at 1 ms,
   * comes before any IMU sample was dequeued, so the body falls for 1 ms: vz = -9.81 mm/s, as in
   * the firmware's first round); the uncertainty grows. */
  CHECK_NEAR(k.state.position.x, 0.5, 1e-5);
  CHECK_NEAR(k.state.position.z, 1.0 - 0.00981, 5e-4);
  CHECK(k.core.P[KC_STATE_PX][KC_STATE_PX] > 1e-4f);
  /* Uniform motion: p' = p + v dt (no drag by default). */
  k.core.S[KC_STATE_PX] = 0.2f;
  for (uint32_t ms = 1001; ms <= 2000; ms++) {
    enqueue_still_imu(&k);
    kt_round(&k, ms);
  }
  CHECK_NEAR(k.state.position.x, 0.7, 1e-3);
  CHECK_NEAR(k.state.velocity.x, 0.2, 1e-4);
  /* The queue holds 20: the 21st measurement is dropped. */
  const tdoaMeasurement_t m = meas_of(origin, 0, 6);
  measurement_t q = {.type = MeasurementTypeTDOA};
  q.data.tdoa = m;
  for (int i = 0; i < 20; i++) {
    CHECK(kt_enqueue(&k, &q));
  }
  CHECK(!kt_enqueue(&k, &q));
  CHECK_EQ(k.n.queue_full, 1);
  kt_round(&k, 2001);
  CHECK_EQ(k.count, 0);
  CHECK_EQ(k.n.tdoa_applied + k.n.tdoa_skipped, 20);
  /* A requested reset happens at the next round, at kalman.initial*. */
  k.params.initialX = 3.0f;
  k.reset_requested = true;
  kt_round(&k, 2002);
  CHECK_NEAR(k.state.position.x, 3.0, 0.0);
  CHECK_EQ(k.n.resets, 2);
  /* The supervisor: a state beyond 100 m or 10 m/s resets at the round after. */
  k.core.S[KC_STATE_PY] = 20.0f;
  kt_round(&k, 2003);
  CHECK(k.reset_requested);
  kt_round(&k, 2004);
  CHECK(!k.reset_requested);
  CHECK_EQ(k.n.resets, 3);
  CHECK_NEAR(k.state.velocity.y, 0.0, 1e-3);
}

/* A point in uniform motion at (0.3, 0.1, 0) m/s from t = 0, the IMU telling only gravity: TDoA
 * alone brings the velocity and the estimate follows within a few cm. Not closer: in flight
 * kalman_core explains part of the initial velocity error as a tilt (about 1 deg here) that a gyro
 * reading 0 never takes back, and keeps a steady lag against it (about 3 cm, vx 0.39 m/s). */
static void test_tracks_moving_point(void) {
  const float start[3] = {1.0f, 1.0f, 1.0f};
  const float v[3] = {0.3f, 0.1f, 0.0f};
  static kt_t k;
  start_at(&k, start);
  float truth[3];
  memcpy(truth, start, sizeof truth);
  int sent = 0;
  for (uint32_t ms = 1; ms <= 6000; ms++) {
    for (int a = 0; a < 3; a++) {
      truth[a] += v[a] * 0.001f;
    }
    enqueue_still_imu(&k);
    if (ms % 5u == 0u || ms % 5u == 3u) {
      const int ar = sent % 8;
      const int an = (ar + 1 + (sent / 8) % 7) % 8;
      sent++;
      const tdoaMeasurement_t m = meas_of(truth, ar, an);
      enqueue_tdoa(&k, &m);
    }
    kt_round(&k, ms);
  }
  float pos[3];
  position(&k, pos);
  printf("  moving point: error %.1f mm, vx %.3f m/s\n", dist3(pos, truth) * 1000.0,
         (double)k.state.velocity.x);
  CHECK(dist3(pos, truth) < 0.05);
  CHECK_NEAR(k.state.velocity.x, 0.3, 0.15);
}

/* cf-sitl's IMU (imu.h): the synthesiser's truth through the sensors task's processing, exact
 * without noise, the body's acceleration and tilt seen through the low-passes, seeded, close to its
 * figures with noise. */
static void test_imu(void) {
  static sitl_imu_t imu;
  Axis3f acc;
  Axis3f gyro;
  sitl_imu_init(&imu, 7u);
  imu.noise = 0u;
  for (int i = 0; i < 100; i++) {
    sitl_imu_sample(&imu, (uint64_t)i * 1000u, &acc, &gyro);
  }
  CHECK_NEAR(acc.z, 1.0, 1e-5);   /* the low-passes' start (settled with the offsets) has decayed */
  CHECK_NEAR(acc.x, 0.0, 1e-6);
  CHECK_NEAR(gyro.y, 0.0, 1e-9);
  /* The body accelerates at 1 m/s^2 in x, pitched 5 degrees (about y: its nose down), rolling at
   * 0.1 rad/s. */
  imu_body_t b = {.t_us = 100000u, .acc = {1.0f, 0.0f, 0.0f}, .omega = {0.1f, 0.0f, 0.0f},
                  .q = {cosf(0.0436332f), 0.0f, sinf(0.0436332f), 0.0f}};
  CHECK(sitl_imu_body(&imu, &b));
  for (int i = 0; i < 200; i++) {
    sitl_imu_sample(&imu, 100000u + (uint64_t)i * 1000u, &acc, &gyro);
  }
  imu_sample_t truth;
  imu_synth_truth(&imu.synth.body, 299000u, &truth);
  CHECK_NEAR(acc.x, truth.acc_g[0], 2e-3);   /* 200 ms: the 30 Hz low-pass has settled */
  CHECK_NEAR(acc.z, truth.acc_g[2], 2e-3);
  CHECK_NEAR(gyro.x, 0.1 * 180.0 / 3.14159265, 1e-3);
  CHECK(acc.x > 0.01f && acc.x < 0.02f);   /* 1 m/s^2 forward (0.102 g), less gravity's reaction
                                              through the 5-degree pitch (0.087 g) */

  /* With noise: 10 s at rest. */
  sitl_imu_init(&imu, 7u);
  double sum_z = 0.0;
  double sum_x = 0.0;
  double sum_gx = 0.0;
  double sq_gx = 0.0;
  const int n = 10000;
  for (int i = 0; i < n; i++) {
    sitl_imu_sample(&imu, (uint64_t)i * 1000u, &acc, &gyro);
    sum_z += (double)acc.z;
    sum_x += (double)acc.x;
    sum_gx += (double)gyro.x;
    sq_gx += (double)gyro.x * (double)gyro.x;
  }
  const double mean_gx = sum_gx / n;
  const double sd_gx = sqrt(sq_gx / n - mean_gx * mean_gx);
  printf("  imu at rest: acc x %.4f z %.5f g, gyro x mean %.4f sd %.4f deg/s\n", sum_x / n,
         sum_z / n, mean_gx, sd_gx);
  const float *o = imu.synth.acc_offset_g;
  CHECK_NEAR(sum_z / n, (double)((1.0f + o[2]) / imu.acc_scale), 1e-3);  /* the scale calibration */
  CHECK_NEAR(sum_x / n, (double)(o[0] / imu.acc_scale), 1e-3);
  CHECK(fabs((double)o[0]) < 0.1);
  CHECK_NEAR(mean_gx, (double)imu.gyro_residual_dps[0], 0.01);  /* the offset calibrated out */
  CHECK(fabs((double)imu.synth.gyro_offset_dps[0]) > 0.01);
  CHECK(sd_gx > 0.05 && sd_gx < 0.3);   /* 0.31 deg/s white, through the 80 Hz low-pass */
  /* The same seed gives the same samples, another seed others. */
  static sitl_imu_t again;
  static sitl_imu_t other;
  sitl_imu_init(&again, 7u);
  sitl_imu_init(&other, 8u);
  sitl_imu_init(&imu, 7u);
  Axis3f acc2;
  Axis3f acc3;
  sitl_imu_sample(&imu, 0u, &acc, &gyro);
  sitl_imu_sample(&again, 0u, &acc2, &gyro);
  sitl_imu_sample(&other, 0u, &acc3, &gyro);
  CHECK(memcmp(&acc, &acc2, sizeof acc) == 0);
  CHECK(memcmp(&acc, &acc3, sizeof acc) != 0);
}

int main(int argc, char **argv) {
  (void)argc;
  test_converges_static();
  test_outlier_thresholds();
  test_single_update();
  test_degenerate_geometry();
  test_schedule();
  test_tracks_moving_point();
  test_imu();
  return check_summary(argv[0]);
}
