/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Every log and param variable of the SITL drone, declared here and nowhere else. Rows point
 * into sitl_t by offset, or name a getter for values computed on read. Adding a row changes the
 * TOC (ids, CRC); cflib picks it up on the next connect.
 *
 * Log groups:
 *   stateEstimate  x, y, z (m), vx, vy, vz (m/s): Bitcraze's Kalman estimator (its externalised
 *                  state), or the ideal feed (fc.posSource 1); while the standalone body is
 *                  active (commander.h: flight commands and no bench), the body's position and
 *                  velocity
 *   kalman         stateX/Y/Z: the same position (the Crazyflie's Kalman state names);
 *                  varPX/PY/PZ: the position variances of the Kalman estimator (its P diagonal,
 *                  m^2)
 *   stabilizer     roll, pitch, yaw (deg): the Kalman estimator's attitude; yaw is the
 *                  standalone body's heading while it is active
 *   pm             vbat (V): a constant nominal battery (SITL_NOMINAL_VBAT), there is no battery
 *   fc             thesis rates (statsCnt, 500 ms) and what budgets need: setpoint velocity,
 *                  sequence and status, P2P-to-setpoint latency (us of DUT time, p99 resolution in
 *                  fc_stats.h), law execution times (us of host CPU time), event counters;
 *                  lawRuns (law executions, fc.controlRate's count) and p2pRx (P2P frames handed
 *                  to the core, fc.P2PRate's count) are cumulative, for the budgets' checks
 *   ctrltarget     the latest setpoint: x, y, z (target, or (0, 0, altitude) for a follower),
 *                  vx, vy, vz (world frame)
 *   tdoaEngine     stRx ... stMiss as rates over 500 ms (Bitcraze's tdoaStats counters); cc, tof,
 *                  tdoa for logId / logOthrId
 *   sitl           SITL counters: frames by kind, Kalman TDoA updates, radio events, TX, link errors,
 *                  injections dropped on a full queue, CRTP packets accepted without effect,
 *                  the standalone body's path length (m) and the flight commands it acted on or
 *                  refused, memory writes, the body states taken for the IMU (PLANT_STATE) and
 *                  refused
 * Params: fc.* (docs/design.md §1; stored in the core's param struct, whose types they match),
 * kalman.* and tdoa3.stddev / tdoaEngine.* (Crazyflie names, stored where the firmware keeps them:
 * kalmanCoreParams_t, the tag's std dev, tdoaStats_t's new ids applied by tdoaStatsUpdate),
 * sitl.* (sitl.imuNoise: bitcraze/imu.h; sitl.flying: drone.h), and the standard groups of cflib's
 * examples that drive nothing here (sitl_std_t in sitl.h): pid_attitude.*, pid_rate.* (the
 * firmware's default gains), stabilizer.estimator / .controller.
 */
#include "sitl_vars.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "sitl.h"

#define AT(field) offsetof(sitl_t, field)
#define SIZE(field) sizeof(((sitl_t *)0)->field)
#define MEM(group, name, type, field) {{group, name, type}, AT(field), SIZE(field), NULL}
#define FUN(group, name, type, getter) {{group, name, type}, 0, 0, getter}

static void put_float(void *out, float v)
{
  memcpy(out, &v, sizeof(v));
}

static void put_u32(void *out, uint32_t v)
{
  memcpy(out, &v, sizeof(v));
}

static uint32_t now_ms(uint64_t now_us)
{
  return (uint32_t)(now_us / 1000u);
}

/* fc.* rates: statsCnt semantics, recomputed (and cached) on read. */
#define FC_RATE_GETTER(fn, rate)                                                  \
  static void fn(void *base, uint64_t now_us, void *out)                          \
  {                                                                               \
    sitl_t *s = base;                                                             \
    put_float(out, fc_rate_read(&s->drone.core.stats.rate, now_ms(now_us)));      \
  }
FC_RATE_GETTER(get_control_rate, control_rate)
FC_RATE_GETTER(get_p2p_rate, p2p_rate)
FC_RATE_GETTER(get_rx_rate, rx_rate)

static void get_lat_mean(void *base, uint64_t now_us, void *out)
{
  (void)now_us;
  const sitl_t *s = base;
  put_float(out, fc_latency_mean_us(&s->drone.core.stats.latency));
}

static void get_lat_p99(void *base, uint64_t now_us, void *out)
{
  (void)now_us;
  const sitl_t *s = base;
  put_u32(out, fc_latency_percentile_us(&s->drone.core.stats.latency, 99));
}

/* Law execution times, us of host CPU time (the counter's ticks per us are in the core). */
#define EXEC_GETTER(fn, stat, convert)                                                      \
  static void fn(void *base, uint64_t now_us, void *out)                                    \
  {                                                                                         \
    (void)now_us;                                                                           \
    const sitl_t *s = base;                                                                 \
    put_float(out, convert(&s->drone.core.stats.stat, s->drone.core.clock.ticks_per_us));   \
  }
EXEC_GETTER(get_afc_mean, afc_exec, fc_exec_mean_us)
EXEC_GETTER(get_afc_max, afc_exec, fc_exec_max_us)
EXEC_GETTER(get_ral_mean, ral_exec, fc_exec_mean_us)
EXEC_GETTER(get_ral_max, ral_exec, fc_exec_max_us)

static void get_p2p_ignored(void *base, uint64_t now_us, void *out)
{
  (void)now_us;
  const sitl_t *s = base;
  const uint32_t *p2p = s->drone.core.stats.p2p;
  put_u32(out, p2p[FC_P2P_IGNORED_NO_TABLE] + p2p[FC_P2P_IGNORED_UNKNOWN_ID] +
                   p2p[FC_P2P_IGNORED_OWN_ID] + p2p[FC_P2P_IGNORED_MISSING]);
}

/* tdoaEngine.st*: the engine keeps counts; the statsCnt rate is computed on read from them. */
static void get_tdoa_rate(sitl_t *s, unsigned which, uint32_t count, uint64_t now_us, void *out)
{
  fc_rate_t *r = &s->tdoa_rates[which];
  r->count = count;
  put_float(out, fc_rate_read(r, now_ms(now_us)));
}

#define TDOA_RATE_GETTER(fn, which, field)                                                    \
  static void fn(void *base, uint64_t now_us, void *out)                                      \
  {                                                                                           \
    sitl_t *s = base;                                                                         \
    get_tdoa_rate(s, which, s->drone.tag.engine.stats.field.rateCounter.count, now_us, out);  \
  }
TDOA_RATE_GETTER(get_st_rx, SITL_ST_RX, packetsReceived)
TDOA_RATE_GETTER(get_st_est, SITL_ST_EST, packetsToEstimator)
TDOA_RATE_GETTER(get_st_time, SITL_ST_TIME, timeIsGood)
TDOA_RATE_GETTER(get_st_found, SITL_ST_FOUND, suitableDataFound)
TDOA_RATE_GETTER(get_st_cc, SITL_ST_CC, clockCorrectionCount)
TDOA_RATE_GETTER(get_st_hit, SITL_ST_HIT, contextHitCount)
TDOA_RATE_GETTER(get_st_miss, SITL_ST_MISS, contextMissCount)

/* stateEstimate and kalman.state*: the standalone body while it is active, else the estimate. */
#define SHOWN_GETTER(fn, which, axis)                                    \
  static void fn(void *base, uint64_t now_us, void *out)                 \
  {                                                                      \
    put_float(out, which((sitl_t *)base, now_us)[axis]);                 \
  }
SHOWN_GETTER(get_x, sitl_shown_pos, 0)
SHOWN_GETTER(get_y, sitl_shown_pos, 1)
SHOWN_GETTER(get_z, sitl_shown_pos, 2)
SHOWN_GETTER(get_vx, sitl_shown_vel, 0)
SHOWN_GETTER(get_vy, sitl_shown_vel, 1)
SHOWN_GETTER(get_vz, sitl_shown_vel, 2)

static void get_yaw(void *base, uint64_t now_us, void *out)
{
  sitl_t *s = base;
  (void)sitl_shown_pos(s, now_us); /* brings the body to now */
  put_float(out, s->body.active ? s->body.yaw_deg : s->drone.attitude[2]);
}

static void get_body_distance(void *base, uint64_t now_us, void *out)
{
  sitl_t *s = base;
  (void)sitl_shown_pos(s, now_us); /* brings the body to now */
  put_float(out, s->body.distance_m);
}

const sitl_log_var_t sitl_log_vars[] = {
  FUN("stateEstimate", "x", SITL_LOG_FLOAT, get_x),
  FUN("stateEstimate", "y", SITL_LOG_FLOAT, get_y),
  FUN("stateEstimate", "z", SITL_LOG_FLOAT, get_z),
  FUN("stateEstimate", "vx", SITL_LOG_FLOAT, get_vx),
  FUN("stateEstimate", "vy", SITL_LOG_FLOAT, get_vy),
  FUN("stateEstimate", "vz", SITL_LOG_FLOAT, get_vz),
  FUN("kalman", "stateX", SITL_LOG_FLOAT, get_x),
  FUN("kalman", "stateY", SITL_LOG_FLOAT, get_y),
  FUN("kalman", "stateZ", SITL_LOG_FLOAT, get_z),
  MEM("kalman", "varPX", SITL_LOG_FLOAT, drone.kalman.core.P[0][0]),
  MEM("kalman", "varPY", SITL_LOG_FLOAT, drone.kalman.core.P[1][1]),
  MEM("kalman", "varPZ", SITL_LOG_FLOAT, drone.kalman.core.P[2][2]),
  MEM("stabilizer", "roll", SITL_LOG_FLOAT, drone.attitude[0]),
  MEM("stabilizer", "pitch", SITL_LOG_FLOAT, drone.attitude[1]),
  FUN("stabilizer", "yaw", SITL_LOG_FLOAT, get_yaw),
  MEM("pm", "vbat", SITL_LOG_FLOAT, std.vbat),
  FUN("fc", "controlRate", SITL_LOG_FLOAT, get_control_rate),
  FUN("fc", "P2PRate", SITL_LOG_FLOAT, get_p2p_rate),
  FUN("fc", "rxRate", SITL_LOG_FLOAT, get_rx_rate),
  MEM("fc", "vx", SITL_LOG_FLOAT, setpoint.velocity.x),
  MEM("fc", "vy", SITL_LOG_FLOAT, setpoint.velocity.y),
  MEM("fc", "vz", SITL_LOG_FLOAT, setpoint.velocity.z),
  MEM("fc", "spSeq", SITL_LOG_UINT32, setpoint.seq),
  MEM("fc", "spStatus", SITL_LOG_UINT8, setpoint.status),
  MEM("fc", "ralStatus", SITL_LOG_UINT8, setpoint.ral_status),
  MEM("fc", "latCount", SITL_LOG_UINT32, drone.core.stats.latency.count),
  FUN("fc", "latMean", SITL_LOG_FLOAT, get_lat_mean),
  MEM("fc", "latMax", SITL_LOG_UINT32, drone.core.stats.latency.max_us),
  FUN("fc", "latP99", SITL_LOG_UINT32, get_lat_p99),
  FUN("fc", "afcMean", SITL_LOG_FLOAT, get_afc_mean),
  FUN("fc", "afcMax", SITL_LOG_FLOAT, get_afc_max),
  FUN("fc", "ralMean", SITL_LOG_FLOAT, get_ral_mean),
  FUN("fc", "ralMax", SITL_LOG_FLOAT, get_ral_max),
  MEM("fc", "lawRuns", SITL_LOG_UINT32, drone.core.stats.law_executions),
  MEM("fc", "p2pRx", SITL_LOG_UINT32, drone.core.stats.p2p_rate.count),
  MEM("fc", "setpoints", SITL_LOG_UINT32, drone.core.stats.setpoints),
  MEM("fc", "p2pTx", SITL_LOG_UINT32, drone.core.stats.p2p_tx),
  MEM("fc", "p2pMalformed", SITL_LOG_UINT32, drone.core.stats.p2p_malformed),
  FUN("fc", "p2pIgnored", SITL_LOG_UINT32, get_p2p_ignored),
  MEM("fc", "tablesOk", SITL_LOG_UINT32, drone.core.stats.tables_accepted),
  MEM("fc", "tablesRejected", SITL_LOG_UINT32, drone.core.stats.tables_rejected),
  MEM("fc", "ralRefusals", SITL_LOG_UINT32, drone.core.stats.ral_refusals),
  MEM("fc", "ralDegenerate", SITL_LOG_UINT32, drone.core.stats.ral_degenerate),
  MEM("ctrltarget", "x", SITL_LOG_FLOAT, setpoint.position.x),
  MEM("ctrltarget", "y", SITL_LOG_FLOAT, setpoint.position.y),
  MEM("ctrltarget", "z", SITL_LOG_FLOAT, setpoint.position.z),
  MEM("ctrltarget", "vx", SITL_LOG_FLOAT, setpoint.velocity.x),
  MEM("ctrltarget", "vy", SITL_LOG_FLOAT, setpoint.velocity.y),
  MEM("ctrltarget", "vz", SITL_LOG_FLOAT, setpoint.velocity.z),
  FUN("tdoaEngine", "stRx", SITL_LOG_FLOAT, get_st_rx),
  FUN("tdoaEngine", "stEst", SITL_LOG_FLOAT, get_st_est),
  FUN("tdoaEngine", "stTime", SITL_LOG_FLOAT, get_st_time),
  FUN("tdoaEngine", "stFound", SITL_LOG_FLOAT, get_st_found),
  FUN("tdoaEngine", "stCc", SITL_LOG_FLOAT, get_st_cc),
  FUN("tdoaEngine", "stHit", SITL_LOG_FLOAT, get_st_hit),
  FUN("tdoaEngine", "stMiss", SITL_LOG_FLOAT, get_st_miss),
  MEM("tdoaEngine", "cc", SITL_LOG_FLOAT, drone.tag.engine.stats.clockCorrection),
  MEM("tdoaEngine", "tof", SITL_LOG_UINT16, drone.tag.engine.stats.tof),
  MEM("tdoaEngine", "tdoa", SITL_LOG_FLOAT, drone.tag.engine.stats.tdoa),
  MEM("sitl", "uwbRx", SITL_LOG_UINT32, drone.n.uwb_rx),
  MEM("sitl", "tdoaBad", SITL_LOG_UINT32, drone.n.tdoa_bad),
  MEM("sitl", "otherRx", SITL_LOG_UINT32, drone.n.other_rx),
  MEM("sitl", "ekfUpdates", SITL_LOG_UINT32, drone.n.ekf_updates),
  MEM("sitl", "ekfRejected", SITL_LOG_UINT32, drone.n.ekf_rejected),
  MEM("sitl", "radioEvents", SITL_LOG_UINT32, drone.n.events),
  MEM("sitl", "txCount", SITL_LOG_UINT32, drone.n.tx_count),
  MEM("sitl", "linkErrors", SITL_LOG_UINT32, n.link_errors),
  MEM("sitl", "queueFull", SITL_LOG_UINT32, n.queue_full),
  MEM("sitl", "crtpRx", SITL_LOG_UINT32, n.crtp_rx),
  MEM("sitl", "crtpIgnored", SITL_LOG_UINT32, n.crtp_ignored),
  MEM("sitl", "foreignDropped", SITL_LOG_UINT32, session.foreign_dropped),
  FUN("sitl", "bodyDist", SITL_LOG_FLOAT, get_body_distance),
  MEM("sitl", "bodyCmds", SITL_LOG_UINT32, body.commands),
  MEM("sitl", "bodyRefused", SITL_LOG_UINT32, body.refused),
  MEM("sitl", "memWrites", SITL_LOG_UINT32, mem.writes),
  MEM("sitl", "plantStates", SITL_LOG_UINT32, drone.imu.synth.bodies),
  MEM("sitl", "plantRefused", SITL_LOG_UINT32, drone.n.plant_refused),
};
const uint16_t sitl_log_var_count = (uint16_t)(sizeof(sitl_log_vars) / sizeof(sitl_log_vars[0]));

static bool check_at_most_1(const void *value)
{
  return *(const uint8_t *)value <= 1u;
}

static bool check_flying(const void *value)
{
  return *(const uint8_t *)value <= SITL_FLYING_ALWAYS;
}

static bool check_match_algo(const void *value)
{
  return *(const uint8_t *)value <= TdoaEngineMatchingAlgorithmYoungest;
}

static bool check_positive(const void *value)
{
  float f;
  memcpy(&f, value, sizeof(f));
  return isfinite(f) && f > 0.0f;
}

static bool check_finite(const void *value)
{
  float f;
  memcpy(&f, value, sizeof(f));
  return isfinite(f);
}

/* stabilizer.estimator: the firmware's 0 (auto) .. 3 (UKF); .controller: 0 (auto) .. 5 (Lee). */
static bool check_estimator(const void *value)
{
  return *(const uint8_t *)value <= 3u;
}

static bool check_controller(const void *value)
{
  return *(const uint8_t *)value <= 5u;
}

#define PAR(group, name, type, field, check) {{group, name, type}, AT(field), SIZE(field), check}

/* The firmware's pid_attitude and pid_rate groups (attitude_pid_controller.c), gains only. */
#define PID_ROWS(group, gains)                                                 \
  PAR(group, "roll_kp", SITL_PARAM_FLOAT, gains[0], check_finite),           \
  PAR(group, "roll_ki", SITL_PARAM_FLOAT, gains[1], check_finite),           \
  PAR(group, "roll_kd", SITL_PARAM_FLOAT, gains[2], check_finite),           \
  PAR(group, "roll_kff", SITL_PARAM_FLOAT, gains[3], check_finite),          \
  PAR(group, "pitch_kp", SITL_PARAM_FLOAT, gains[4], check_finite),          \
  PAR(group, "pitch_ki", SITL_PARAM_FLOAT, gains[5], check_finite),          \
  PAR(group, "pitch_kd", SITL_PARAM_FLOAT, gains[6], check_finite),          \
  PAR(group, "pitch_kff", SITL_PARAM_FLOAT, gains[7], check_finite),         \
  PAR(group, "yaw_kp", SITL_PARAM_FLOAT, gains[8], check_finite),            \
  PAR(group, "yaw_ki", SITL_PARAM_FLOAT, gains[9], check_finite),            \
  PAR(group, "yaw_kd", SITL_PARAM_FLOAT, gains[10], check_finite),           \
  PAR(group, "yaw_kff", SITL_PARAM_FLOAT, gains[11], check_finite)

const sitl_param_var_t sitl_param_vars[] = {
  PAR("fc", "formationControl", SITL_PARAM_UINT8, drone.core.params.formation_control, NULL),
  PAR("fc", "missingDrone", SITL_PARAM_UINT8, drone.core.params.missing_index, NULL),
  PAR("fc", "mode", SITL_PARAM_UINT8, drone.core.params.mode, check_at_most_1),
  PAR("fc", "p2pTxRate", SITL_PARAM_UINT16, drone.core.params.p2p_tx_rate_hz, NULL),
  PAR("fc", "missingTimeout", SITL_PARAM_UINT32, drone.core.params.missing_timeout_ms, NULL),
  PAR("fc", "posSource", SITL_PARAM_UINT8, drone.core.params.pos_source, check_at_most_1),
  PAR("kalman", "initialX", SITL_PARAM_FLOAT, drone.kalman.params.initialX, check_finite),
  PAR("kalman", "initialY", SITL_PARAM_FLOAT, drone.kalman.params.initialY, check_finite),
  PAR("kalman", "initialZ", SITL_PARAM_FLOAT, drone.kalman.params.initialZ, check_finite),
  PAR("kalman", "resetEstimation", SITL_PARAM_UINT8, drone.ekf_params.reset, NULL),
  PAR("tdoaEngine", "matchAlgo", SITL_PARAM_UINT8, drone.match_algo, check_match_algo),
  PAR("tdoaEngine", "logId", SITL_PARAM_UINT8, drone.tag.engine.stats.newAnchorId, NULL),
  PAR("tdoaEngine", "logOthrId", SITL_PARAM_UINT8, drone.tag.engine.stats.newRemoteAnchorId, NULL),
  PAR("tdoa3", "stddev", SITL_PARAM_FLOAT, drone.tag.std_dev, check_positive),
  PAR("sitl", "radioId", SITL_PARAM_UINT8 | SITL_PARAM_RONLY, drone.radio_id, NULL),
  PAR("sitl", "imuNoise", SITL_PARAM_UINT8, drone.imu.noise, check_at_most_1),
  PAR("sitl", "flying", SITL_PARAM_UINT8, drone.flying_mode, check_flying),
  PAR("stabilizer", "estimator", SITL_PARAM_UINT8, std.estimator, check_estimator),
  PAR("stabilizer", "controller", SITL_PARAM_UINT8, std.controller, check_controller),
  PID_ROWS("pid_attitude", std.pid_attitude),
  PID_ROWS("pid_rate", std.pid_rate),
};
const uint16_t sitl_param_var_count = (uint16_t)(sizeof(sitl_param_vars) / sizeof(sitl_param_vars[0]));
