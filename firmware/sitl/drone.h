/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The SITL drone: what runs on the DUT between its UWB radio and its commander, with the
 * locodeck's event model (docs/lps_tdoa3.md §6, §7). Every UWB radio event at DUT time t
 * (packet received, packet sent, timeout) is handled in this order:
 *
 *   1. fc_on_uwb_event (hybrid mode runs the formation law here, thesis Algorithm 2);
 *   2. a received frame is classified by MAC payload byte 0:
 *        0xF1 -> fc_handle_p2p (p2p mode runs the law after a stored frame, Algorithm 3);
 *        0x30 -> TDoA3 decode -> Bitcraze's TDoA engine (uwb/tdoa3_tag.h) -> the measurement
 *                joins the estimator's queue;
 *        other frames are counted and dropped; every frame counts in tdoaEngine.stRx;
 *   3. a new setpoint is reported (on_setpoint);
 *   4. the DUT's own P2P TX when due, if the radio is not still sending the previous frame.
 *      fc.p2pTxRate = 0 is the thesis fork's gate: on an event at tick T (ms) the frame goes out
 *      when next < T, and then next = T + (rand() % 10) - 5 (so half the time the next event
 *      may send again at once). A rate > 0 is the core's own period; the radio timeout is then
 *      shortened so that an event happens at the next TX time.
 *   The TX is scheduled 500 us after the event (DW1000 delayed TX, as the fork); the packet-sent
 *   event follows when the frame is on the air (PHR + data at 6.8 Mbit/s, see drone.c).
 *   With no event for 500 ms a timeout event happens (the tag's 500 ms event timeout); the
 *   radio event ends with the tag's statistics step (tdoaStatsUpdate).
 *
 * Besides the radio events, every millisecond of DUT time (the stabilizer's 1 kHz loop) is an
 * estimator tick: an IMU sample (bitcraze/imu.h: the BMI088 synthesised from the latest body state
 * the bench sent, PLANT_STATE, then the sensors task's calibration and low-pass) joins the queue,
 * then one round of Bitcraze's Kalman task runs (bitcraze/kalman_task.h: prediction at 100 Hz,
 * process noise, every queued TDoA update, finalize, externalize). An internal radio event due at
 * a tick runs after it (an injected frame or body state for that time runs before both, sitl.c's
 * order). Before the first body state the IMU reports a level drone at rest.
 *
 * quadIsFlying (supervisorIsFlying(), which kalmanCorePredict takes) selects kalman_core's motion
 * model. In flight it takes the accelerometer's z axis as thrust and gets lateral acceleration
 * from the attitude only (a quadrotor accelerates sideways by tilting, which the gyro sees); on
 * the ground it integrates all three accelerometer axes. The firmware's supervisor says flying
 * once the motors' thrust shows the drone airborne; cf-sitl has no motors, so (sitl.flying = 2,
 * the default) it says flying while the latest body state is airborne, more than SITL_AIRBORNE_M
 * above the first one's height (the start on the floor), AND its specific force lies on the body's
 * z axis within SITL_THRUST_AXIS_MS2, i.e. while the body moves as the flight model assumes. A
 * flying 6-DoF plant (specific force along the thrust axis but for drag) is in flight from
 * take-off to landing, as on a Crazyflie; the ideal tracker of hil/plant.py, which accelerates
 * sideways without tilting, is in the ground model while it accelerates sideways, the one model
 * its IMU agrees with. Measured on afc_converge (xy estimate error after engage, 6 s): 0.036 m
 * with the ground model throughout (sitl.flying = 0), 0.87 m with the firmware's rule alone
 * (sitl.flying = 1: airborne; the filter, seeing no tilt, cannot follow the tracker's sideways
 * acceleration), 0.048 m with the default; docs/crazyflie.md §10.2. sitl.flying = 3 is always
 * flying.
 *
 * The estimate (stateEstimate, stabilizer.roll/pitch/yaw) is the Kalman task's externalised state
 * (fc.posSource = uwb) or the latest ideal sample from the bench (fc.posSource = ideal); it is
 * handed to the core after every tick once the estimator has applied a TDoA update, or at every
 * ideal sample. The SITL has no clock model of its own: its DW1000 TX stamps are extrapolated
 * at the nominal 63.8976 GHz from the latest injected RX stamp.
 *
 * Portable: no OS calls; time is an argument (now_us, DUT microseconds).
 */
#ifndef SITL_DRONE_H
#define SITL_DRONE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "fc_core.h"
#include "imu.h"
#include "kalman_task.h"
#include "tdoa3_tag.h"

#define SITL_UWB_TIMEOUT_US 500000u
#define SITL_TX_DELAY_US 500u
#define SITL_TICK_US 1000u      /* the stabilizer loop, RATE_MAIN_LOOP = 1 kHz */

/* The DUT's own transmissions and setpoints go out through these (to the bench link). */
typedef void (*sitl_tx_fn)(void *ctx, const uint8_t *frame, size_t len, uint64_t tx_ticks, uint64_t tx_us);
typedef void (*sitl_setpoint_fn)(void *ctx, const fc_setpoint_t *sp);

#define SITL_AIRBORNE_M 0.05f      /* height above the start that counts as airborne */
#define SITL_THRUST_AXIS_MS2 0.5f  /* specific force off the body's z axis a flight still has */

enum { SITL_FLYING_NEVER = 0, SITL_FLYING_AIRBORNE = 1, SITL_FLYING_THRUST = 2, SITL_FLYING_ALWAYS = 3 };

typedef struct {
  uint8_t reset;          /* kalman.resetEstimation: write 1 to restart the estimator at
                             kalman.initialX/Y/Z (kalman.params.initial*) at the next tick */
} sitl_ekf_params_t;

typedef struct {
  uint32_t uwb_rx;        /* frames received (every kind) */
  uint32_t tdoa_bad;      /* 0x30 frames the decoder refused */
  uint32_t other_rx;      /* frames neither TDoA3 nor P2P */
  uint32_t ekf_updates;   /* TDoA updates applied */
  uint32_t ekf_rejected;  /* TDoA updates skipped (outlier filter, estimate on an anchor) or
                             dropped on a full estimator queue */
  uint32_t events;        /* UWB radio events */
  uint32_t tx_count;      /* frames transmitted */
  uint32_t plant_refused; /* body states refused (not finite, zero quaternion) */
} sitl_drone_counters_t;

typedef struct {
  uint8_t radio_id;
  fc_core_t core;
  uwb_tag_t tag;          /* Bitcraze's TDoA engine behind the tag's receive path */
  uint8_t match_algo;     /* tdoaEngine.matchAlgo */
  kt_t kalman;            /* Bitcraze's Kalman estimator task */
  sitl_imu_t imu;         /* the BMI088 from the bench's body states */
  uint8_t flying_mode;    /* sitl.flying: SITL_FLYING_* */
  float start_z;          /* height of the first body state */
  sitl_ekf_params_t ekf_params;
  uint64_t next_tick_us;  /* the next estimator tick */
  float est_pos[3], est_vel[3];    /* stateEstimate */
  float attitude[3];      /* stabilizer.roll/pitch/yaw, deg */
  bool have_ideal;
  float ideal_pos[3], ideal_vel[3];
  uint64_t last_event_us;
  bool tx_busy;
  uint64_t tx_done_us;
  int64_t next_tx_tick;   /* thesis gate, ms */
  uint32_t prng;          /* xorshift32 standing in for the fork's rand() */
  bool have_clock_ref;
  uint64_t ref_ticks, ref_us;
  uint32_t last_sp_seq;
  sitl_drone_counters_t n;
  sitl_tx_fn on_tx;
  sitl_setpoint_fn on_setpoint;
  void *cb_ctx;
} sitl_drone_t;

void sitl_drone_init(sitl_drone_t *d, uint8_t radio_id, uint32_t seed, sitl_tx_fn on_tx,
                     sitl_setpoint_fn on_setpoint, void *cb_ctx);
/* kalman.resetEstimation: the estimator restarts at kalman.initialX/Y/Z at the next tick. */
void sitl_drone_reset_estimator(sitl_drone_t *d, uint64_t now_us);
/* Re-derives stateEstimate after fc.posSource changed: the estimator's state (once it applied a
 * TDoA update; else from the next tick on), or the latest ideal sample (if one came), handed to
 * the core at once. */
void sitl_drone_pos_source_changed(sitl_drone_t *d, uint64_t now_us);
/* Applies tdoaEngine.matchAlgo (0, 1 or 2). */
void sitl_drone_set_match_algo(sitl_drone_t *d, uint8_t algo);

/* A frame received at DUT time now_us with the DW1000 RX stamp rx_ticks (40 bits). */
void sitl_drone_receive(sitl_drone_t *d, const uint8_t *frame, size_t len, uint64_t rx_ticks,
                        uint64_t now_us);
/* The bench's true state of the DUT at now_us. */
void sitl_drone_ideal(sitl_drone_t *d, const float pos[3], const float vel[3], uint64_t now_us);
/* The bench's body state of the DUT (PLANT_STATE) for the IMU; false (counted) if refused. */
bool sitl_drone_body(sitl_drone_t *d, const imu_body_t *b);
/* Time of the next internal event (estimator tick, packet sent or timeout); always exists. */
uint64_t sitl_drone_next_event(const sitl_drone_t *d);
/* Handles the internal events due at now_us (call when now_us == sitl_drone_next_event). */
void sitl_drone_run_event(sitl_drone_t *d, uint64_t now_us);

#endif
