/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "sitl.h"

#include <stddef.h>
#include <string.h>

#include "imu_link.h"
#include "link_crc32.h"
#include "sitl_vars.h"

enum { LINK_CH_ECHO = 0, LINK_CH_SOURCE = 1 };
enum { PLATFORM_CH_COMMAND = 0, PLATFORM_CH_VERSION = 1, PLATFORM_CH_APP = 2 };
enum { VERSION_PROTOCOL = 0, VERSION_FIRMWARE = 1, VERSION_DEVICE_TYPE = 2 };
enum { SUP_CH_INFO = 0, SUP_CH_COMMAND = 1 };
enum { SUP_GET_STATE_BITFIELD = 0x0C, SUP_ARM = 0x01, SUP_RECOVER = 0x02, SUP_RESPONSE = 0x80 };
enum { SUP_BIT_CAN_BE_ARMED = 0, SUP_BIT_IS_ARMED = 1, SUP_BIT_CAN_FLY = 3 };

static const char source_magic[] = "Bitcraze Crazyflie";

/* --- upstream plumbing --- */

static void link_emit(void *ctx, const uint8_t *pkt, size_t len)
{
  sitl_t *s = ctx;
  crtp_packet_t pk;
  crtp_init(&pk, CRTP_PORT_PLATFORM, PLATFORM_CH_APP);
  memcpy(pk.data, pkt, len);
  pk.size = (uint8_t)len;
  crtp_send(&s->out, &pk);
}

static void report(sitl_t *s, const link_err_t *e)
{
  s->n.link_errors++;
  link_tx_error(&s->link_tx, e);
}

static void report_code(sitl_t *s, uint8_t code, const link_msg_t *m)
{
  link_err_t e = {code, m->type, s->link_rx.expected, m->seq};
  report(s, &e);
}

static void on_drone_tx(void *ctx, const uint8_t *frame, size_t len, uint64_t tx_ticks, uint64_t tx_us)
{
  sitl_t *s = ctx;
  s->tx_since_hello++;
  if ((s->streams & LINK_CAP_TX_MIRROR) != 0) {
    link_tx_uwb(&s->link_tx, frame, len, tx_ticks, tx_us);
  }
}

static void on_drone_setpoint(void *ctx, const fc_setpoint_t *sp)
{
  sitl_t *s = ctx;
  s->setpoint = *sp;
  if ((s->streams & LINK_CAP_SETPOINT) == 0) {
    return;
  }
  bool velocity = sp->kind == FC_SETPOINT_VELOCITY;
  const fc_vec3_t *v = velocity ? &sp->velocity : &sp->position;
  link_setpoint_t out = {
    .sp_seq = sp->seq,
    .t_us = sp->issued_us,
    .kind = velocity ? LINK_SP_VELOCITY : LINK_SP_POSITION,
    .status = sp->status,
    .flags = sp->z_hold ? LINK_SP_FLAG_Z_HOLD : 0u,
    .v = {v->x, v->y, v->z},
    .z_hold = sp->z_hold ? sp->position.z : 0.0f,
  };
  link_tx_setpoint(&s->link_tx, &out);
}

static void on_param_changed(void *ctx, uint16_t id)
{
  sitl_t *s = ctx;
  size_t offset = s->param.vars[id].offset;
  if (offset == offsetof(sitl_t, drone.ekf_params.reset) && s->drone.ekf_params.reset != 0) {
    sitl_drone_reset_estimator(&s->drone, s->now_us);
  } else if (offset == offsetof(sitl_t, drone.match_algo)) {
    sitl_drone_set_match_algo(&s->drone, s->drone.match_algo);
  } else if (offset == offsetof(sitl_t, drone.core.params.pos_source)) {
    sitl_drone_pos_source_changed(&s->drone, s->now_us);
  }
}

static void sitl_std_init(sitl_std_t *std)
{
  /* platform_defaults_cf2.h: PID_{ROLL,PITCH,YAW}_{KP,KI,KD,KFF}, and the same _RATE_ gains */
  static const float attitude[12] = {6.0f, 3.0f, 0.0f, 0.0f, 6.0f, 3.0f, 0.0f, 0.0f, 6.0f, 1.0f, 0.35f, 0.0f};
  static const float rate[12] = {250.0f, 500.0f, 2.5f, 0.0f, 250.0f, 500.0f, 2.5f, 0.0f,
                                 120.0f, 16.7f, 0.0f, 0.0f};
  memcpy(std->pid_attitude, attitude, sizeof(attitude));
  memcpy(std->pid_rate, rate, sizeof(rate));
  std->estimator = SITL_ESTIMATOR_KALMAN;
  std->controller = 0;
  std->vbat = SITL_NOMINAL_VBAT;
}

int sitl_init(sitl_t *s, uint8_t radio_id, uint32_t seed, crtp_sink_t out)
{
  memset(s, 0, sizeof(*s));
  s->out = out;
  sitl_drone_init(&s->drone, radio_id, seed, on_drone_tx, on_drone_setpoint, s);
  for (unsigned i = 0; i < SITL_ST_COUNT; i++) {
    fc_rate_init(&s->tdoa_rates[i], FC_RATE_INTERVAL_MS);
  }
  sitl_evq_init(&s->queue);
  sitl_body_init(&s->body);
  sitl_mem_init(&s->mem);
  sitl_std_init(&s->std);
  sitl_session_init(&s->session);
  link_rx_init(&s->link_rx);
  link_tx_init(&s->link_tx, link_emit, s);
  if (sitl_log_init(&s->log, sitl_log_vars, sitl_log_var_count, s) != 0) {
    return -1;
  }
  return sitl_param_init(&s->param, sitl_param_vars, sitl_param_var_count, s, on_param_changed, s) != 0 ? -2 : 0;
}

/* --- bench link (app channel) --- */

static void send_ack(sitl_t *s)
{
  link_ack_t a = {
    .t_us = s->now_us,
    .frames = s->frames,
    .frames_crc = s->frames_crc,
    .errors = s->link_tx.errors,
    .queued = (uint16_t)s->queue.count,
    .tx_count = s->tx_since_hello,
    .sp_seq = s->drone.last_sp_seq,
  };
  link_tx_ack(&s->link_tx, &a);
}

static void handle_hello(sitl_t *s, const link_msg_t *m)
{
  bool ok = m->version == LINK_VERSION;
  link_tx_restart(&s->link_tx);
  sitl_evq_init(&s->queue);
  s->frames = 0;
  s->frames_crc = 0;
  s->tx_since_hello = 0;
  s->lockstep = ok && (m->flags & LINK_HELLO_FLAG_LOCKSTEP) != 0;
  s->bench = true;
  sitl_body_init(&s->body); /* the bench's plant is in charge from now on */
  s->streams = ok ? (uint16_t)(m->caps & (LINK_CAP_TX_MIRROR | LINK_CAP_SETPOINT)) : 0u;
  s->window_base_us = s->now_us;
  link_tx_hello_ack(&s->link_tx, SITL_LINK_CAPS, s->lockstep ? LINK_HELLO_FLAG_LOCKSTEP : 0u,
                    s->drone.radio_id, s->now_us);
  if (!ok) {
    report_code(s, LINK_E_VERSION, m);
  }
}

static void handle_advance(sitl_t *s, const link_msg_t *m)
{
  if (!s->lockstep) {
    report_code(s, LINK_E_NOT_LOCKSTEP, m);
  } else if (m->t_us < s->now_us) {
    report_code(s, LINK_E_TIME_BACKWARDS, m);
  } else if (m->t_us - s->now_us > LINK_MAX_ADVANCE_US) {
    report_code(s, LINK_E_TOO_FAR, m);
  } else {
    sitl_run_until(s, m->t_us);
    s->window_base_us = m->t_us;
  }
  send_ack(s);
}

/* An injected event at its time (s->now_us). */
static void run_injected(sitl_t *s, const sitl_event_t *ev)
{
  if (ev->kind == SITL_EV_UWB) {
    sitl_drone_receive(&s->drone, ev->frame, ev->len, ev->rx_ticks, s->now_us);
  } else if (ev->kind == SITL_EV_BODY) {
    (void)sitl_drone_body(&s->drone, &ev->body);
  } else {
    sitl_drone_ideal(&s->drone, ev->pos, ev->vel, s->now_us);
  }
}

/* An injected UWB frame, ideal sample or body state: queued for its time in lockstep, else handled now. In
 * lockstep its time is window base + dt >= the DUT's time (the base is the last ADVANCE target). */
static void handle_injection(sitl_t *s, const link_msg_t *m)
{
  sitl_event_t ev;
  memset(&ev, 0, sizeof(ev));
  ev.t_us = s->lockstep ? s->window_base_us + m->dt_us : s->now_us;
  if (m->kind == LINK_MSG_UWB) {
    ev.kind = SITL_EV_UWB;
    ev.rx_ticks = m->rx_ticks;
    ev.len = (uint8_t)m->len;
    memcpy(ev.frame, m->data, m->len);
  } else if (m->kind == LINK_MSG_PLANT_STATE) {
    ev.kind = SITL_EV_BODY;
    imu_body_from_link(&ev.body, m, ev.t_us);
  } else {
    ev.kind = SITL_EV_IDEAL;
    memcpy(ev.pos, m->pos, sizeof(ev.pos));
    memcpy(ev.vel, m->vel, sizeof(ev.vel));
  }
  if (ev.t_us > s->now_us) {
    if (!sitl_evq_push(&s->queue, &ev)) {
      s->n.queue_full++;
      report_code(s, LINK_E_QUEUE_FULL, m);
      return;
    }
  } else {
    run_injected(s, &ev);
  }
  if (m->kind == LINK_MSG_UWB) {
    s->frames++;
    s->frames_crc = link_crc32(s->frames_crc, m->data, m->len);
  }
}

static void handle_app(sitl_t *s, const crtp_packet_t *rx)
{
  link_rx_result_t res;
  link_rx_feed(&s->link_rx, rx->data, rx->size, &res);
  for (unsigned i = 0; i < res.nerr; i++) {
    report(s, &res.err[i]);
  }
  if (!res.has_msg) {
    return;
  }
  const link_msg_t *m = &res.msg;
  switch (m->kind) {
    case LINK_MSG_HELLO:
      handle_hello(s, m);
      break;
    case LINK_MSG_ADVANCE:
      handle_advance(s, m);
      break;
    case LINK_MSG_UWB:
    case LINK_MSG_IDEAL_POS:
    case LINK_MSG_PLANT_STATE:
      handle_injection(s, m);
      break;
    case LINK_MSG_TABLE:
      link_tx_table_result(&s->link_tx, (int8_t)fc_table_upload(&s->drone.core, m->data, m->len),
                           (uint16_t)m->len);
      break;
  }
}

/* --- CRTP ports --- */

static void handle_link(sitl_t *s, const crtp_packet_t *rx)
{
  if (rx->channel == LINK_CH_ECHO) {
    crtp_send(&s->out, rx);
  } else if (rx->channel == LINK_CH_SOURCE) {
    crtp_packet_t pk;
    crtp_init(&pk, CRTP_PORT_LINK, LINK_CH_SOURCE);
    memset(pk.data, 0, sizeof(pk.data));
    memcpy(pk.data, source_magic, sizeof(source_magic) - 1u);
    pk.size = CRTP_MAX_DATA;
    crtp_send(&s->out, &pk);
  }
  /* channel 2 (sink) and 3 (null) are ignored, as by the firmware */
}

static void reply_string(sitl_t *s, const crtp_packet_t *rx, const char *text)
{
  crtp_packet_t pk = *rx;
  size_t n = strlen(text);
  memcpy(&pk.data[1], text, n + 1u);
  pk.size = (uint8_t)(n + 2u);
  crtp_send(&s->out, &pk);
}

static void handle_platform(sitl_t *s, const crtp_packet_t *rx)
{
  if (rx->channel == PLATFORM_CH_APP) {
    handle_app(s, rx);
  } else if (rx->channel == PLATFORM_CH_COMMAND) {
    crtp_send(&s->out, rx); /* platform commands are echoed (continuous wave: no radio here) */
  } else if (rx->channel == PLATFORM_CH_VERSION && rx->size >= 1) {
    if (rx->data[0] == VERSION_PROTOCOL) {
      crtp_packet_t pk = *rx;
      int32_t v = SITL_PROTOCOL_VERSION;
      memcpy(&pk.data[1], &v, sizeof(v));
      pk.size = 5;
      crtp_send(&s->out, &pk);
    } else if (rx->data[0] == VERSION_FIRMWARE) {
      reply_string(s, rx, SITL_FIRMWARE_TAG);
    } else if (rx->data[0] == VERSION_DEVICE_TYPE) {
      reply_string(s, rx, SITL_DEVICE_TYPE);
    }
  }
}

static void handle_supervisor(sitl_t *s, const crtp_packet_t *rx)
{
  crtp_packet_t pk;
  crtp_init(&pk, CRTP_PORT_SUPERVISOR, rx->channel);
  if (rx->size < 1) {
    return;
  }
  uint8_t cmd = rx->data[0];
  pk.data[0] = (uint8_t)(SUP_RESPONSE | cmd);
  if (rx->channel == SUP_CH_INFO && cmd == SUP_GET_STATE_BITFIELD) {
    uint16_t bits = (uint16_t)(1u << SUP_BIT_CAN_BE_ARMED);
    if (s->armed) {
      bits |= (uint16_t)((1u << SUP_BIT_IS_ARMED) | (1u << SUP_BIT_CAN_FLY));
    }
    pk.data[1] = (uint8_t)(bits & 0xFFu);
    pk.data[2] = (uint8_t)(bits >> 8);
    pk.size = 3;
  } else if (rx->channel == SUP_CH_COMMAND && cmd == SUP_ARM && rx->size >= 2) {
    s->armed = rx->data[1] != 0;
    pk.data[1] = 1;
    pk.data[2] = s->armed ? 1u : 0u;
    pk.size = 3;
  } else if (rx->channel == SUP_CH_COMMAND && cmd == SUP_RECOVER) {
    pk.data[1] = 1;
    pk.data[2] = 1; /* never crashed: nothing flies */
    pk.size = 3;
  } else {
    s->n.crtp_ignored++; /* emergency stop and the rest: accepted */
    return;
  }
  crtp_send(&s->out, &pk);
}

void sitl_handle(sitl_t *s, const crtp_packet_t *rx)
{
  s->n.crtp_rx++;
  switch (rx->port) {
    case CRTP_PORT_LINK:
      handle_link(s, rx);
      break;
    case CRTP_PORT_PLATFORM:
      handle_platform(s, rx);
      break;
    case CRTP_PORT_LOG:
      sitl_log_handle(&s->log, rx, s->now_us, &s->out);
      break;
    case CRTP_PORT_PARAM:
      sitl_param_handle(&s->param, rx, &s->out);
      break;
    case CRTP_PORT_MEM:
      if (!sitl_mem_handle(&s->mem, rx, &s->out)) {
        s->n.crtp_ignored++;
      }
      break;
    case CRTP_PORT_SUPERVISOR:
      handle_supervisor(s, rx);
      break;
    default:
      if (sitl_body_port(rx) && !s->bench && !s->lockstep) {
        sitl_body_handle(&s->body, rx, s->now_us, s->drone.est_pos, s->mem.traj, sizeof(s->mem.traj));
      } else {
        /* flight ports while a bench drives cf-sitl, console input and unknown ports */
        s->n.crtp_ignored++;
      }
      break;
  }
}

const float *sitl_shown_pos(sitl_t *s, uint64_t now_us)
{
  if (!s->body.active) {
    return s->drone.est_pos;
  }
  sitl_body_advance(&s->body, s->mem.traj, sizeof(s->mem.traj), now_us);
  return s->body.pos;
}

const float *sitl_shown_vel(sitl_t *s, uint64_t now_us)
{
  if (!s->body.active) {
    return s->drone.est_vel;
  }
  sitl_body_advance(&s->body, s->mem.traj, sizeof(s->mem.traj), now_us);
  return s->body.vel;
}

/* --- scheduler --- */

uint64_t sitl_next_due(const sitl_t *s)
{
  uint64_t t = sitl_drone_next_event(&s->drone);
  uint64_t tl;
  const sitl_event_t *e = sitl_evq_peek(&s->queue);
  if (e != NULL && e->t_us < t) {
    t = e->t_us;
  }
  if (sitl_log_next_due(&s->log, &tl) && tl < t) {
    t = tl;
  }
  return t;
}

void sitl_run_until(sitl_t *s, uint64_t t_us)
{
  for (;;) {
    const sitl_event_t *e = sitl_evq_peek(&s->queue);
    uint64_t td = sitl_drone_next_event(&s->drone);
    uint64_t tl = 0;
    bool has_log = sitl_log_next_due(&s->log, &tl);
    /* Ties: injected events first, then the radio's own events, then log samples (a sample at
     * t shows everything that happened at t). */
    if (e != NULL && e->t_us <= t_us && e->t_us <= td && (!has_log || e->t_us <= tl)) {
      sitl_event_t ev = *e;
      sitl_evq_pop(&s->queue);
      s->now_us = ev.t_us;
      run_injected(s, &ev);
    } else if (td <= t_us && (!has_log || td <= tl)) {
      s->now_us = td;
      sitl_drone_run_event(&s->drone, td);
    } else if (has_log && tl <= t_us) {
      s->now_us = tl;
      sitl_log_run_due(&s->log, tl, &s->out);
    } else {
      break;
    }
  }
  if (t_us > s->now_us) {
    s->now_us = t_us;
  }
  sitl_body_advance(&s->body, s->mem.traj, sizeof(s->mem.traj), s->now_us);
}

void sitl_link_lost(sitl_t *s, bool lockstep)
{
  sitl_log_reset(&s->log);
  sitl_body_link_lost(&s->body);
  s->bench = false;
  s->streams = 0;
  s->lockstep = lockstep;
}
