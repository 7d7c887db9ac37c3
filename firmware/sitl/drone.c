/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "drone.h"

#include <math.h>
#include <string.h>

#include "tdoa3_decode.h"

#define MASK40 0xFFFFFFFFFFull
#define TICKS_PER_10US 638976u    /* 63.8976 GHz = 638976 ticks per 10 us */
#define PHR_US 25u                /* 21-bit PHY header at 850 kbit/s */
#define RS_BLOCK_BITS 330u        /* Reed-Solomon: 48 parity bits per 330 data bits */
#define RS_PARITY_BITS 48u
#define FCS_BYTES 2u

static uint32_t prng_next(sitl_drone_t *d)
{
  uint32_t x = d->prng;
  x ^= x << 13;
  x ^= x >> 17;
  x ^= x << 5;
  d->prng = x;
  return x;
}

/* Time from the TX stamp (RMARKER, start of the PHY header) to the end of the frame. */
static uint64_t frame_duration_us(size_t len)
{
  uint32_t bits = (uint32_t)(len + FCS_BYTES) * 8u;
  uint32_t coded = bits + RS_PARITY_BITS * ((bits + RS_BLOCK_BITS - 1u) / RS_BLOCK_BITS);
  return PHR_US + (coded * 100u + 680u) / 681u; /* 6.81 Mbit/s, rounded up */
}

static uint64_t dw_ticks_at(const sitl_drone_t *d, uint64_t t_us)
{
  uint64_t base_ticks = d->have_clock_ref ? d->ref_ticks : 0u;
  uint64_t delta_us = d->have_clock_ref ? t_us - d->ref_us : t_us;
  return (base_ticks + (delta_us * TICKS_PER_10US + 5u) / 10u) & MASK40;
}

/* The externalised state as stateEstimate and stabilizer.roll/pitch/yaw. */
static void take_estimate(sitl_drone_t *d)
{
  const state_t *st = &d->kalman.state;
  d->est_pos[0] = st->position.x;
  d->est_pos[1] = st->position.y;
  d->est_pos[2] = st->position.z;
  d->est_vel[0] = st->velocity.x;
  d->est_vel[1] = st->velocity.y;
  d->est_vel[2] = st->velocity.z;
  d->attitude[0] = st->attitude.roll;
  d->attitude[1] = st->attitude.pitch;
  d->attitude[2] = st->attitude.yaw;
}

void sitl_drone_reset_estimator(sitl_drone_t *d, uint64_t now_us)
{
  (void)now_us;
  d->kalman.reset_requested = true;
  d->ekf_params.reset = 0;
}

void sitl_drone_set_match_algo(sitl_drone_t *d, uint8_t algo)
{
  d->match_algo = algo;
  d->tag.engine.matchingAlgorithm = (tdoaEngineMatchingAlgorithm_t)algo;
}

void sitl_drone_init(sitl_drone_t *d, uint8_t radio_id, uint32_t seed, sitl_tx_fn on_tx,
                     sitl_setpoint_fn on_setpoint, void *cb_ctx)
{
  memset(d, 0, sizeof(*d));
  d->radio_id = radio_id;
  fc_init(&d->core, radio_id);
  uwb_tag_init(&d->tag, 0, TdoaEngineMatchingAlgorithmRandom);
  d->match_algo = TdoaEngineMatchingAlgorithmRandom;
  kt_init(&d->kalman, 0, false);
  d->flying_mode = SITL_FLYING_THRUST;
  sitl_imu_init(&d->imu, seed);
  take_estimate(d);
  d->next_tick_us = SITL_TICK_US;
  d->prng = seed != 0 ? seed : 1u;
  d->on_tx = on_tx;
  d->on_setpoint = on_setpoint;
  d->cb_ctx = cb_ctx;
}

static void publish_estimate(sitl_drone_t *d, uint64_t now_us)
{
  fc_vec3_t p = {d->est_pos[0], d->est_pos[1], d->est_pos[2]};
  fc_set_own_estimate(&d->core, p, now_us);
}

/* supervisorIsFlying() as cf-sitl decides it (see drone.h). */
static bool is_flying(const sitl_drone_t *d)
{
  if (d->flying_mode == SITL_FLYING_ALWAYS) {
    return true;
  }
  const imu_body_t *b = &d->imu.synth.body;
  if (d->flying_mode == SITL_FLYING_NEVER || !d->imu.synth.have_body || !(b->pos[2] > d->start_z + SITL_AIRBORNE_M)) {
    return false;
  }
  if (d->flying_mode == SITL_FLYING_AIRBORNE) {
    return true;
  }
  imu_sample_t truth;
  imu_synth_truth(b, b->t_us, &truth);
  const float side = sqrtf(truth.acc_g[0] * truth.acc_g[0] + truth.acc_g[1] * truth.acc_g[1]);
  return side * IMU_GRAVITY_MS2 <= SITL_THRUST_AXIS_MS2;
}

/* One stabilizer tick: the IMU sample, then a round of the Kalman task. */
static void estimator_tick(sitl_drone_t *d, uint64_t now_us)
{
  measurement_t gyro = {.type = MeasurementTypeGyroscope};
  measurement_t acc = {.type = MeasurementTypeAcceleration};
  sitl_imu_sample(&d->imu, now_us, &acc.data.acceleration.acc, &gyro.data.gyroscope.gyro);
  (void)kt_enqueue(&d->kalman, &gyro);
  (void)kt_enqueue(&d->kalman, &acc);
  d->kalman.quad_is_flying = is_flying(d);
  const kt_counters_t before = d->kalman.n;
  kt_round(&d->kalman, (uint32_t)(now_us / 1000u));
  d->n.ekf_updates += d->kalman.n.tdoa_applied - before.tdoa_applied;
  d->n.ekf_rejected += d->kalman.n.tdoa_skipped - before.tdoa_skipped;
  if (d->core.params.pos_source == FC_POS_UWB) {
    take_estimate(d);
    if (d->n.ekf_updates > 0) {
      publish_estimate(d, now_us);
    }
  }
}

static void on_measurement(void *ctx, const tdoaMeasurement_t *m)
{
  sitl_drone_t *d = ctx;
  measurement_t q = {.type = MeasurementTypeTDOA};
  q.data.tdoa = *m;
  if (!kt_enqueue(&d->kalman, &q)) {
    d->n.ekf_rejected++;
  }
}

static void handle_frame(sitl_drone_t *d, const uint8_t *frame, size_t len, uint64_t rx_ticks,
                         uint64_t now_us)
{
  d->n.uwb_rx++;
  uint8_t type = len > UWB_MAC_HEADER_LEN ? frame[UWB_MAC_HEADER_LEN] : 0;
  if (len > UWB_MAC_HEADER_LEN && type == UWB_PACKET_TYPE_P2P) {
    uwb_tag_count_rx(&d->tag);
    (void)fc_handle_p2p(&d->core, frame, len, now_us);
    return;
  }
  if (len > UWB_MAC_HEADER_LEN && type == UWB_PACKET_TYPE_TDOA3) {
    uwb_tdoa3_t pkt;
    fc_count_tdoa3_rx(&d->core);
    if (uwb_tdoa3_decode(frame, len, &pkt) != UWB_TDOA3_OK) {
      d->n.tdoa_bad++;
      uwb_tag_count_rx(&d->tag);
      return;
    }
    uwb_tag_process(&d->tag, &pkt, rx_ticks, (uint32_t)(now_us / 1000u), on_measurement, d);
    return;
  }
  d->n.other_rx++;
  uwb_tag_count_rx(&d->tag);
}

static void try_tx(sitl_drone_t *d, uint64_t now_us)
{
  if (d->tx_busy) {
    return;
  }
  bool thesis_gate = d->core.params.p2p_tx_rate_hz == 0;
  int64_t tick = (int64_t)(now_us / 1000u);
  if (thesis_gate && !(d->next_tx_tick < tick)) {
    return;
  }
  uint8_t frame[FC_P2P_FRAME_LEN];
  size_t len = fc_p2p_tx(&d->core, now_us, frame, sizeof(frame));
  if (len == 0) {
    return;
  }
  if (thesis_gate) {
    d->next_tx_tick = tick + (int64_t)(prng_next(d) % 10u) - 5;
  }
  uint64_t tx_us = now_us + SITL_TX_DELAY_US;
  d->tx_busy = true;
  d->tx_done_us = tx_us + frame_duration_us(len);
  d->n.tx_count++;
  if (d->on_tx != NULL) {
    d->on_tx(d->cb_ctx, frame, len, dw_ticks_at(d, tx_us), tx_us);
  }
}

static void notify_setpoint(sitl_drone_t *d)
{
  fc_setpoint_t sp;
  if (fc_get_setpoint(&d->core, &sp) && sp.seq != d->last_sp_seq) {
    d->last_sp_seq = sp.seq;
    if (d->on_setpoint != NULL) {
      d->on_setpoint(d->cb_ctx, &sp);
    }
  }
}

/* One UWB radio event; frame is NULL for packet-sent and timeout events. */
static void radio_event(sitl_drone_t *d, const uint8_t *frame, size_t len, uint64_t rx_ticks,
                        uint64_t now_us)
{
  d->n.events++;
  d->last_event_us = now_us;
  fc_on_uwb_event(&d->core, now_us);
  if (frame != NULL) {
    handle_frame(d, frame, len, rx_ticks, now_us);
  }
  notify_setpoint(d);
  try_tx(d, now_us);
  uwb_tag_on_event(&d->tag, (uint32_t)(now_us / 1000u));
}

void sitl_drone_receive(sitl_drone_t *d, const uint8_t *frame, size_t len, uint64_t rx_ticks,
                        uint64_t now_us)
{
  d->have_clock_ref = true;
  d->ref_ticks = rx_ticks & MASK40;
  d->ref_us = now_us;
  radio_event(d, frame, len, rx_ticks & MASK40, now_us);
}

void sitl_drone_pos_source_changed(sitl_drone_t *d, uint64_t now_us)
{
  if (d->core.params.pos_source == FC_POS_IDEAL) {
    if (d->have_ideal) {
      memcpy(d->est_pos, d->ideal_pos, sizeof(d->est_pos));
      memcpy(d->est_vel, d->ideal_vel, sizeof(d->est_vel));
      publish_estimate(d, now_us);
    }
  } else if (d->n.ekf_updates > 0) {
    take_estimate(d);
    publish_estimate(d, now_us);
  }
}

bool sitl_drone_body(sitl_drone_t *d, const imu_body_t *b)
{
  const bool first = !d->imu.synth.have_body;
  if (!sitl_imu_body(&d->imu, b)) {
    d->n.plant_refused++;
    return false;
  }
  if (first) {
    d->start_z = b->pos[2];
  }
  return true;
}

void sitl_drone_ideal(sitl_drone_t *d, const float pos[3], const float vel[3], uint64_t now_us)
{
  d->have_ideal = true;
  memcpy(d->ideal_pos, pos, sizeof(d->ideal_pos));
  memcpy(d->ideal_vel, vel, sizeof(d->ideal_vel));
  if (d->core.params.pos_source == FC_POS_IDEAL) {
    memcpy(d->est_pos, pos, sizeof(d->est_pos));
    memcpy(d->est_vel, vel, sizeof(d->est_vel));
    publish_estimate(d, now_us);
  }
}

static uint64_t next_radio_event(const sitl_drone_t *d)
{
  uint64_t t = d->last_event_us + SITL_UWB_TIMEOUT_US;
  if (d->tx_busy && d->tx_done_us < t) {
    t = d->tx_done_us;
  }
  /* With a TX rate the tag's event timeout ends at the next TX time (only a time still ahead:
   * a TX the core refused, e.g. without an estimate yet, is retried at the next event). */
  uint64_t next_tx = d->core.next_tx_us;
  if (!d->tx_busy && d->core.params.p2p_tx_rate_hz != 0 && next_tx > d->last_event_us && next_tx < t) {
    t = next_tx;
  }
  return t;
}

uint64_t sitl_drone_next_event(const sitl_drone_t *d)
{
  const uint64_t radio = next_radio_event(d);
  return d->next_tick_us < radio ? d->next_tick_us : radio;
}

void sitl_drone_run_event(sitl_drone_t *d, uint64_t now_us)
{
  if (now_us >= d->next_tick_us) {
    estimator_tick(d, now_us);
    d->next_tick_us = (now_us / SITL_TICK_US + 1u) * SITL_TICK_US;
  }
  if (now_us >= next_radio_event(d)) {
    if (d->tx_busy && now_us >= d->tx_done_us) {
      d->tx_busy = false;
    }
    radio_event(d, NULL, 0, 0, now_us);
  }
}
