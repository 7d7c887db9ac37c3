/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The core way: the project's firmware/core (AFC, RAL, P2P) on stock crazyflie-firmware,
 * triggered as the thesis's algorithms, as cf-sitl does (firmware/sitl/drone.c):
 *   every UWB event (every injected frame) starts with fc_on_uwb_event: hybrid mode runs the law
 *   there (Algorithm 2); a P2P frame (payload[0] 0xF1) then goes to fc_handle_p2p, which in p2p
 *   mode runs the law after a stored frame (Algorithm 3); a TDoA3 frame (0x30) is counted for
 *   fc.rxRate (Bitcraze's lpsTdoa3Tag, TDoA engine and Kalman filter handle it through the fake
 *   DW1000).
 * The own estimate handed to the core is Bitcraze's stateEstimate.x/y/z (the Kalman filter) read
 * at the start of each event, or the bench's IDEAL_POS with fc.posSource = 1. A new core setpoint
 * goes to the commander in world-frame velocity mode (a leader's as an absolute position), yaw
 * rate 0, at the CRTP setpoint priority. The own P2P TX uses the thesis fork's gate with
 * fc.p2pTxRate = 0 (drone.c's try_tx: on an event at tick T it sends when next < T, then
 * next = T + rand() % 10 - 5), else the core's own period.
 *
 * Log and param names are cf-sitl's fc.* (firmware/sitl/sitl_vars.c). The log task reads the rates
 * through fc_rate_read, which updates their caches while the link task counts events: a benign
 * race of the same kind as Bitcraze's statsCnt.
 */
#include "app_glue.h"

#include <string.h>

#include "commander.h"
#include "log.h"
#include "param.h"
#include "stabilizer_types.h"
#include "usec_time.h"

#include "fc_core.h"
#include "linkframe.h"
#include "setpoint_capture.h"

#define P2P_GATE_SPREAD_MS 10u
#define P2P_GATE_OFFSET_MS 5

static fc_core_t core;
static fc_setpoint_t last_sp;      /* the fc.vx/vy/vz, spSeq, spStatus, ralStatus log variables */
static logVarId_t est_id[3];
static bool est_ids_ok;
static bool have_ideal;
static float ideal_pos[3];
static int64_t next_tx_tick;
static uint32_t prng;

static uint32_t exec_clock_us(void *ctx)
{
  (void)ctx;
  return (uint32_t)usecTimestamp();
}

static uint32_t prng_next(void)
{
  uint32_t x = prng;
  x ^= x << 13;
  x ^= x >> 17;
  x ^= x << 5;
  prng = x;
  return x;
}

uint16_t app_glue_caps(void)
{
  return LINK_CAP_TABLE | LINK_CAP_IDEAL_POS;
}

void app_glue_init(uint8_t radio_id)
{
  fc_init(&core, radio_id);
  fc_set_exec_clock(&core, exec_clock_us, NULL, 1.0f);
  est_id[0] = logGetVarId("stateEstimate", "x");
  est_id[1] = logGetVarId("stateEstimate", "y");
  est_id[2] = logGetVarId("stateEstimate", "z");
  est_ids_ok = logVarIdIsValid(est_id[0]) && logVarIdIsValid(est_id[1]) && logVarIdIsValid(est_id[2]);
  prng = radio_id != 0 ? radio_id : 1u;
}

static void publish_estimate(uint64_t now_us)
{
  if (core.params.pos_source == FC_POS_IDEAL) {
    if (have_ideal) {
      fc_vec3_t p = {ideal_pos[0], ideal_pos[1], ideal_pos[2]};
      (void)fc_set_own_estimate(&core, p, now_us);
    }
  } else if (est_ids_ok) {
    fc_vec3_t p = {logGetFloat(est_id[0]), logGetFloat(est_id[1]), logGetFloat(est_id[2])};
    (void)fc_set_own_estimate(&core, p, now_us);
  }
}

static void issue_setpoint(void)
{
  fc_setpoint_t sp;
  if (!fc_get_setpoint(&core, &sp) || sp.seq == last_sp.seq) {
    return;
  }
  last_sp = sp;
  setpoint_t out;
  memset(&out, 0, sizeof(out));
  out.velocity_body = false;
  out.mode.roll = modeDisable;
  out.mode.pitch = modeDisable;
  out.mode.yaw = modeVelocity; /* heading held: yaw rate 0 */
  if (sp.kind == FC_SETPOINT_VELOCITY) {
    out.mode.x = modeVelocity;
    out.mode.y = modeVelocity;
    out.velocity.x = sp.velocity.x;
    out.velocity.y = sp.velocity.y;
    if (sp.z_hold) {
      out.mode.z = modeAbs;
      out.position.z = sp.position.z;
    } else {
      out.mode.z = modeVelocity;
      out.velocity.z = sp.velocity.z;
    }
  } else {
    out.mode.x = modeAbs;
    out.mode.y = modeAbs;
    out.mode.z = modeAbs;
    out.position.x = sp.position.x;
    out.position.y = sp.position.y;
    out.position.z = sp.position.z;
  }
  setpoint_capture_issue(&out, COMMANDER_PRIORITY_CRTP, sp.status, sp.issued_us);
}

void app_glue_uwb_event(const uint8_t *frame, size_t len, uint64_t now_us)
{
  publish_estimate(now_us);
  fc_on_uwb_event(&core, now_us);
  if (len > FC_P2P_TYPE_OFFSET) {
    uint8_t type = frame[FC_P2P_TYPE_OFFSET];
    if (type == FC_P2P_TYPE) {
      (void)fc_handle_p2p(&core, frame, len, now_us);
    } else if (type == 0x30u) { /* TDoA3 anchor packet (lpsTdoa3Tag's PACKET_TYPE_TDOA3) */
      fc_count_tdoa3_rx(&core);
    }
  }
  issue_setpoint();
}

size_t app_glue_p2p_tx(uint64_t now_us, uint8_t *buf, size_t cap)
{
  bool thesis_gate = core.params.p2p_tx_rate_hz == 0;
  int64_t tick = (int64_t)(now_us / 1000u);
  if (thesis_gate && !(next_tx_tick < tick)) {
    return 0;
  }
  size_t len = fc_p2p_tx(&core, now_us, buf, cap);
  if (len != 0 && thesis_gate) {
    next_tx_tick = tick + (int64_t)(prng_next() % P2P_GATE_SPREAD_MS) - P2P_GATE_OFFSET_MS;
  }
  return len;
}

bool app_glue_table(const uint8_t *blob, size_t len, int8_t *status)
{
  *status = (int8_t)fc_table_upload(&core, blob, len);
  return true;
}

bool app_glue_ideal(const float pos[3], const float vel[3], uint64_t now_us)
{
  (void)vel;
  have_ideal = true;
  memcpy(ideal_pos, pos, sizeof(ideal_pos));
  if (core.params.pos_source == FC_POS_IDEAL) {
    publish_estimate(now_us);
  }
  return true;
}

/* --- fc.* log variables computed on read (cf-sitl's getters) --- */

#define RATE_GETTER(fn, field)                       \
  static float fn(uint32_t timestamp, void *data)    \
  {                                                  \
    (void)data;                                      \
    return fc_rate_read(&core.stats.field, timestamp); \
  }
RATE_GETTER(get_control_rate, control_rate)
RATE_GETTER(get_p2p_rate, p2p_rate)
RATE_GETTER(get_rx_rate, rx_rate)

#define EXEC_GETTER(fn, stat, convert)                              \
  static float fn(uint32_t timestamp, void *data)                   \
  {                                                                 \
    (void)timestamp;                                                \
    (void)data;                                                     \
    return convert(&core.stats.stat, core.clock.ticks_per_us);      \
  }
EXEC_GETTER(get_afc_mean, afc_exec, fc_exec_mean_us)
EXEC_GETTER(get_afc_max, afc_exec, fc_exec_max_us)
EXEC_GETTER(get_ral_mean, ral_exec, fc_exec_mean_us)
EXEC_GETTER(get_ral_max, ral_exec, fc_exec_max_us)

static float get_lat_mean(uint32_t timestamp, void *data)
{
  (void)timestamp;
  (void)data;
  return fc_latency_mean_us(&core.stats.latency);
}

static uint32_t get_lat_p99(uint32_t timestamp, void *data)
{
  (void)timestamp;
  (void)data;
  return fc_latency_percentile_us(&core.stats.latency, 99);
}

static uint32_t get_p2p_ignored(uint32_t timestamp, void *data)
{
  (void)timestamp;
  (void)data;
  const uint32_t *p2p = core.stats.p2p;
  return p2p[FC_P2P_IGNORED_NO_TABLE] + p2p[FC_P2P_IGNORED_UNKNOWN_ID] + p2p[FC_P2P_IGNORED_OWN_ID] +
         p2p[FC_P2P_IGNORED_MISSING];
}

static const logByFunction_t control_rate_fn = {.aquireFloat = get_control_rate, .data = NULL};
static const logByFunction_t p2p_rate_fn = {.aquireFloat = get_p2p_rate, .data = NULL};
static const logByFunction_t rx_rate_fn = {.aquireFloat = get_rx_rate, .data = NULL};
static const logByFunction_t lat_mean_fn = {.aquireFloat = get_lat_mean, .data = NULL};
static const logByFunction_t lat_p99_fn = {.acquireUInt32 = get_lat_p99, .data = NULL};
static const logByFunction_t afc_mean_fn = {.aquireFloat = get_afc_mean, .data = NULL};
static const logByFunction_t afc_max_fn = {.aquireFloat = get_afc_max, .data = NULL};
static const logByFunction_t ral_mean_fn = {.aquireFloat = get_ral_mean, .data = NULL};
static const logByFunction_t ral_max_fn = {.aquireFloat = get_ral_max, .data = NULL};
static const logByFunction_t p2p_ignored_fn = {.acquireUInt32 = get_p2p_ignored, .data = NULL};

LOG_GROUP_START(fc)
LOG_ADD_BY_FUNCTION(LOG_FLOAT, controlRate, &control_rate_fn)
LOG_ADD_BY_FUNCTION(LOG_FLOAT, P2PRate, &p2p_rate_fn)
LOG_ADD_BY_FUNCTION(LOG_FLOAT, rxRate, &rx_rate_fn)
LOG_ADD(LOG_FLOAT, vx, &last_sp.velocity.x)
LOG_ADD(LOG_FLOAT, vy, &last_sp.velocity.y)
LOG_ADD(LOG_FLOAT, vz, &last_sp.velocity.z)
LOG_ADD(LOG_UINT32, spSeq, &last_sp.seq)
LOG_ADD(LOG_UINT8, spStatus, &last_sp.status)
LOG_ADD(LOG_UINT8, ralStatus, &last_sp.ral_status)
LOG_ADD(LOG_UINT32, latCount, &core.stats.latency.count)
LOG_ADD_BY_FUNCTION(LOG_FLOAT, latMean, &lat_mean_fn)
LOG_ADD(LOG_UINT32, latMax, &core.stats.latency.max_us)
LOG_ADD_BY_FUNCTION(LOG_UINT32, latP99, &lat_p99_fn)
LOG_ADD_BY_FUNCTION(LOG_FLOAT, afcMean, &afc_mean_fn)
LOG_ADD_BY_FUNCTION(LOG_FLOAT, afcMax, &afc_max_fn)
LOG_ADD_BY_FUNCTION(LOG_FLOAT, ralMean, &ral_mean_fn)
LOG_ADD_BY_FUNCTION(LOG_FLOAT, ralMax, &ral_max_fn)
LOG_ADD(LOG_UINT32, lawRuns, &core.stats.law_executions)
LOG_ADD(LOG_UINT32, p2pRx, &core.stats.p2p_rate.count)
LOG_ADD(LOG_UINT32, setpoints, &core.stats.setpoints)
LOG_ADD(LOG_UINT32, p2pTx, &core.stats.p2p_tx)
LOG_ADD(LOG_UINT32, p2pMalformed, &core.stats.p2p_malformed)
LOG_ADD_BY_FUNCTION(LOG_UINT32, p2pIgnored, &p2p_ignored_fn)
LOG_ADD(LOG_UINT32, tablesOk, &core.stats.tables_accepted)
LOG_ADD(LOG_UINT32, tablesRejected, &core.stats.tables_rejected)
LOG_ADD(LOG_UINT32, ralRefusals, &core.stats.ral_refusals)
LOG_ADD(LOG_UINT32, ralDegenerate, &core.stats.ral_degenerate)
LOG_GROUP_STOP(fc)

/* Written directly into the core's params, as cf-sitl does (their types match). Bitcraze's param
 * system does not validate: an fc.mode other than 0/1 stops the law (fc_core.h), an fc.posSource
 * other than 1 means the Kalman estimate. */
PARAM_GROUP_START(fc)
PARAM_ADD(PARAM_UINT8, formationControl, &core.params.formation_control)
PARAM_ADD(PARAM_UINT8, missingDrone, &core.params.missing_index)
PARAM_ADD(PARAM_UINT8, mode, &core.params.mode)
PARAM_ADD(PARAM_UINT16, p2pTxRate, &core.params.p2p_tx_rate_hz)
PARAM_ADD(PARAM_UINT32, missingTimeout, &core.params.missing_timeout_ms)
PARAM_ADD(PARAM_UINT8, posSource, &core.params.pos_source)
PARAM_GROUP_STOP(fc)
