/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The raw BMI088 counts from the bench's body states; the model and its two sides are in imu_plant.h. */
#include "imu_plant.h"

#include <math.h>
#include <stdatomic.h>

#include "imu_link.h"

#define COUNT_MAX 32767.0f
#define COUNT_MIN (-32768.0f)

void imu_plant_seed(imu_plant_t *p, uint32_t seed)
{
  p->seed = seed;
}

bool imu_plant_state(imu_plant_t *p, const link_msg_t *m, uint64_t now_us)
{
  imu_body_t b;
  imu_body_from_link(&b, m, now_us);
  if (m->kind != LINK_MSG_PLANT_STATE || !imu_synth_body_valid(&b)) {
    p->refused++;
    return false;
  }
  const uint32_t seq = p->seq;
  p->seq = seq + 1u;
  atomic_thread_fence(memory_order_seq_cst);
  p->inbox = b;
  atomic_thread_fence(memory_order_seq_cst);
  p->seq = seq + 2u;
  p->states++;
  return true;
}

void imu_plant_link_error(imu_plant_t *p, const link_err_t *e)
{
  if (e->code == LINK_E_MALFORMED && e->rx_type == LINK_T_PLANT_STATE) {
    p->refused++;
  }
}

/* The newest published state into the synthesiser, unless the link side is writing it (the copy
 * is staged in p rather than on the stack: this runs on the sensors task's small stack). */
static void take(imu_plant_t *p)
{
  const uint32_t seq = p->seq;
  atomic_thread_fence(memory_order_seq_cst);
  if ((seq & 1u) != 0u || seq == p->taken) {
    return;
  }
  p->staged = p->inbox;
  atomic_thread_fence(memory_order_seq_cst);
  if (p->seq != seq) {
    return;
  }
  if (!p->seeded) {
    imu_synth_init(&p->synth, p->seed);
    p->seeded = true;
  }
  (void)imu_synth_set_body(&p->synth, &p->staged); /* valid: imu_plant_state checked it */
  p->taken = seq;
}

static void start_synthesising(imu_plant_t *p)
{
  for (int i = 0; i < 3; i++) {
    if (p->real_gyro.n > 0u) {
      p->synth.gyro_offset_dps[i] = p->real_gyro.mean[i] / IMU_PLANT_GYRO_LSB_PER_DPS;
    }
    if (p->real_acc.n > 0u) {
      p->synth.acc_offset_g[i] = p->real_acc.mean[i] / IMU_PLANT_ACC_LSB_PER_G - (i == 2 ? 1.0f : 0.0f);
    }
  }
}

/* Whether the sample at now_us is synthesised: a state arrived within the timeout. */
static bool fresh(imu_plant_t *p, uint64_t now_us)
{
  take(p);
  const uint64_t t = p->synth.body.t_us;
  const bool on = p->taken != 0u && (now_us <= t || now_us - t <= IMU_PLANT_TIMEOUT_US);
  if (on && !p->synthesising) {
    start_synthesising(p);
  }
  p->synthesising = on;
  return on;
}

static void track(imu_plant_mean_t *m, const int16_t raw[3])
{
  if (m->n < IMU_PLANT_MEAN_SAMPLES) {
    m->n++;
  }
  for (int i = 0; i < 3; i++) {
    m->mean[i] += ((float)raw[i] - m->mean[i]) / (float)m->n;
  }
}

static int16_t counts(float v)
{
  const float r = roundf(v);
  return (int16_t)(r > COUNT_MAX ? COUNT_MAX : r < COUNT_MIN ? COUNT_MIN : r);
}

/* One sample: gyro (deg/s) or accelerometer (g) of a synthesised one, in counts. */
static bool sample(imu_plant_t *p, uint64_t now_us, int16_t raw[3], bool gyro)
{
  if (!fresh(p, now_us)) {
    track(gyro ? &p->real_gyro : &p->real_acc, raw);
    p->real_samples++;
    return false;
  }
  imu_sample_t s;
  imu_synth_sample(&p->synth, now_us, &s);
  for (int i = 0; i < 3; i++) {
    raw[i] = gyro ? counts(s.gyro_dps[i] * IMU_PLANT_GYRO_LSB_PER_DPS)
                  : counts(s.acc_g[i] * IMU_PLANT_ACC_LSB_PER_G);
  }
  p->synth_samples++;
  return true;
}

bool imu_plant_gyro(imu_plant_t *p, uint64_t now_us, int16_t raw[3])
{
  return sample(p, now_us, raw, true);
}

bool imu_plant_accel(imu_plant_t *p, uint64_t now_us, int16_t raw[3])
{
  return sample(p, now_us, raw, false);
}
