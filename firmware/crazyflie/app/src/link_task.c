/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The bench link on the app channel (CRTP port 13, channel 2, docs/crazyflie.md §2;
 * firmware/LINK_FRAMES.md), with firmware/link's reassembler and encoder, the same code as
 * cf-sitl. appMain is the app task (app-config: priority 3, 4 KB stack) and never blocks for
 * longer than one receive wait of 1 ms (at 1,400 packets/s the app channel's queue lasts 7 ms,
 * docs/crazyflie.md §2), so it also polls, at least once per millisecond:
 *   - the app channel's overflow flag (cleared as it is read): its 10-slot queue dropped packets
 *     (they never reached the link). Reported as ERROR QUEUE_FULL with rx_type 0
 *     (LINK_FRAMES.md §5, "The Crazyflie app"), counted in hil.overflows; the next packet then
 *     also shows a SEQ_GAP;
 *   - the injection FIFO: injected UWB frames wait here while the fake DW1000 still holds the
 *     previous one; each accepted frame starts a UWB event (app_glue_uwb_event) and the task
 *     yields, so that Bitcraze's uwbTask (same priority) handles it at once (docs/crazyflie.md §3);
 *   - frames the firmware transmitted through the fake DW1000, sent upstream as UWB_TX with their
 *     DW1000 TX time, and the core way's own P2P frames;
 *   - the latest captured commander setpoint, sent as SETPOINT when its number changes.
 * PLANT_STATE (announced, caps bit 7) is handed on arrival to the IMU from the plant
 * (imu_plant.h): Bitcraze's sensors task then reads synthesised BMI088 counts (imu_wrap.c).
 * Real time only (a Crazyflie cannot run in lockstep): DUT time is usecTimestamp(); ADVANCE is
 * answered NOT_LOCKSTEP + ACK, as LINK_FRAMES.md §4 says. The fake DW1000's SYS_TIME is the latest
 * injected RX stamp extrapolated at the nominal 63.8976 GHz, as cf-sitl's clock (docs/crazyflie.md
 * §4.3). Upstream packets go through appchannelSendDataPacket (never blocks); one the CRTP TX queue
 * (200 deep, docs/crazyflie.md §2) refuses is counted in hil.upDropped.
 * The same frames also come over SWD (SEGGER RTT, firmware/link/rtt.h, LINK_FRAMES.md §10): every
 * loop drains the RTT down buffer while the injection FIFO has room (the rest waits in the buffer
 * and in OpenOCD), and upstream packets go to the transport that carried the latest HELLO; one the
 * RTT up buffer has no room for is dropped and counted in hil.upDropped too.
 */
#include <string.h>

#include "FreeRTOS.h"
#include "task.h"

#include "app.h"
#include "app_channel.h"
#include "configblock.h"
#include "log.h"
#include "param.h"
#include "usec_time.h"

#include "link_crc32.h"
#include "linkframe.h"
#include "rtt.h"

#include "app_counters.h"
#include "app_glue.h"
#include "dw1000_bus.h"
#include "imu_plant.h"
#include "setpoint_capture.h"

#define MASK40 0xFFFFFFFFFFull
#define HALF40 0x8000000000ull
#define TICKS_PER_10US 638976u    /* 63.8976 GHz */
/* The fork's delayed TX (cf-sitl's SITL_TX_DELAY_US; docs/lps_tdoa3.md §3). */
#define TX_DELAY_US 500u
#define RX_WAIT_MS 1
#define PENDING_MAX 4u
#define STACK_CHECK_EVERY 256u
#define BASE_CAPS (LINK_CAP_UWB_RX | LINK_CAP_TX_MIRROR | LINK_CAP_SETPOINT | LINK_CAP_COMPACT | \
                   LINK_CAP_PLANT_STATE)
#define RTT_UP_SIZE 1024u   /* LINK_FRAMES.md §10: ~10 ms of the heaviest scenario's upstream */
#define RTT_DOWN_SIZE 512u  /* never loses: what does not fit waits in OpenOCD */

typedef struct {
  uint8_t frame[LINK_FRAME_MAX];
  uint8_t len;
  uint64_t rx_ticks;
} pending_t;

typedef struct {
  link_rx_t rx;
  link_tx_t tx;
  uint8_t radio_id;
  uint16_t streams;          /* LINK_CAP_TX_MIRROR / LINK_CAP_SETPOINT as the HELLO asked */
  uint32_t frames, frames_crc, tx_since_hello, sp_sent;
  bool have_ref;
  uint64_t ref_ticks, ref_us; /* the latest injected RX stamp and when it was injected */
  pending_t pending[PENDING_MAX];
  uint8_t head, count;
} link_state_t;

/* app.h declares appMain() without a prototype. */
void appMain(void);

static link_state_t st;
app_counters_t app_n;
static uint32_t stack_free_words; /* uxTaskGetStackHighWaterMark of this task */
rtt_cb_t _SEGGER_RTT;              /* OpenOCD's rtt setup finds it (make rtt-server: its ELF symbol) */
static uint8_t rtt_up[RTT_UP_SIZE], rtt_down[RTT_DOWN_SIZE];
static rtt_link_t rtt;
static bool up_rtt;                /* the latest HELLO came over RTT */

static void emit(void *ctx, const uint8_t *pkt, size_t len)
{
  (void)ctx;
  if (up_rtt) {
    if (!rtt_link_send(&rtt, pkt, len)) {
      app_n.up_dropped++;
    }
    return;
  }
  uint8_t buf[APPCHANNEL_MTU];
  memcpy(buf, pkt, len);
  if (appchannelSendDataPacket(buf, len) == 0) {
    app_n.up_dropped++;
  }
}

static void report(const link_err_t *e)
{
  app_n.link_errors++;
  link_tx_error(&st.tx, e);
}

static void report_code(uint8_t code, const link_msg_t *m)
{
  link_err_t e = {code, m->type, st.rx.expected, m->seq};
  report(&e);
}

/* DW1000 ticks at DUT time t_us, and back (40 bits; before the first injection, from 0). */
static uint64_t ticks_at(uint64_t t_us)
{
  uint64_t base = st.have_ref ? st.ref_ticks : 0u;
  uint64_t dt = st.have_ref ? t_us - st.ref_us : t_us;
  return (base + (dt * TICKS_PER_10US + 5u) / 10u) & MASK40;
}

static uint64_t us_at(uint64_t ticks)
{
  uint64_t d = (ticks - (st.have_ref ? st.ref_ticks : 0u)) & MASK40;
  uint64_t base = st.have_ref ? st.ref_us : 0u;
  if (d >= HALF40) {
    uint64_t back = ((MASK40 + 1u - d) * 10u) / TICKS_PER_10US;
    return back < base ? base - back : 0u;
  }
  return base + (d * 10u) / TICKS_PER_10US;
}

static void send_ack(void)
{
  link_setpoint_t sp;
  link_ack_t a = {
    .t_us = usecTimestamp(),
    .frames = st.frames,
    .frames_crc = st.frames_crc,
    .errors = st.tx.errors,
    .queued = st.count,
    .tx_count = st.tx_since_hello,
    .sp_seq = setpoint_capture_latest(&sp) ? sp.sp_seq : 0u,
  };
  link_tx_ack(&st.tx, &a);
}

static void handle_hello(const link_msg_t *m)
{
  bool ok = m->version == LINK_VERSION;
  link_tx_restart(&st.tx);
  st.count = 0;
  st.frames = 0;
  st.frames_crc = 0;
  st.tx_since_hello = 0;
  st.streams = ok ? (uint16_t)(m->caps & (LINK_CAP_TX_MIRROR | LINK_CAP_SETPOINT)) : 0u;
  link_tx_hello_ack(&st.tx, (uint16_t)(BASE_CAPS | app_glue_caps()), 0u, st.radio_id, usecTimestamp());
  if (!ok) {
    report_code(LINK_E_VERSION, m);
  }
}

static void queue_uwb(const link_msg_t *m)
{
  if (st.count == PENDING_MAX) {
    app_n.queue_full++;
    report_code(LINK_E_QUEUE_FULL, m);
    return;
  }
  pending_t *p = &st.pending[(st.head + st.count) % PENDING_MAX];
  memcpy(p->frame, m->data, m->len);
  p->len = (uint8_t)m->len;
  p->rx_ticks = m->rx_ticks & MASK40;
  st.count++;
  st.frames++;
  st.frames_crc = link_crc32(st.frames_crc, m->data, m->len);
}

static void handle_packet(const uint8_t *pkt, size_t len, bool from_rtt)
{
  if (pkt[0] == LINK_T_HELLO) {
    up_rtt = from_rtt;
  }
  link_rx_result_t res;
  link_rx_feed(&st.rx, pkt, len, &res);
  for (unsigned i = 0; i < res.nerr; i++) {
    imu_plant_link_error(&app_imu, &res.err[i]);
    report(&res.err[i]);
  }
  if (!res.has_msg) {
    return;
  }
  const link_msg_t *m = &res.msg;
  int8_t status = 0;
  switch (m->kind) {
    case LINK_MSG_HELLO:
      handle_hello(m);
      break;
    case LINK_MSG_ADVANCE:
      report_code(LINK_E_NOT_LOCKSTEP, m);
      send_ack();
      break;
    case LINK_MSG_UWB:
      queue_uwb(m);
      break;
    case LINK_MSG_IDEAL_POS:
      if (!app_glue_ideal(m->pos, m->vel, usecTimestamp())) {
        app_n.ignored++;
      }
      break;
    case LINK_MSG_PLANT_STATE: /* real time: taken on arrival, its dt_us ignored (LINK_FRAMES.md §4) */
      (void)imu_plant_state(&app_imu, m, usecTimestamp()); /* a refused one counts in hil.plantRefused */
      break;
    case LINK_MSG_TABLE:
      if (app_glue_table(m->data, m->len, &status)) {
        link_tx_table_result(&st.tx, status, (uint16_t)m->len);
      } else {
        app_n.ignored++;
        report_code(LINK_E_UNKNOWN_TYPE, m);
      }
      break;
  }
}

static void send_tx(const uint8_t *frame, size_t len, uint64_t tx_ticks, uint64_t tx_us)
{
  if (len < LINK_MAC_HEADER_LEN + 1u || len > LINK_FRAME_MAX) {
    app_n.tx_bad++;
    return;
  }
  app_n.tx_up++;
  st.tx_since_hello++;
  if ((st.streams & LINK_CAP_TX_MIRROR) != 0) {
    link_tx_uwb(&st.tx, frame, len, tx_ticks, tx_us);
  }
}

/* Hands waiting frames to the fake DW1000, each one a UWB event. */
static void pump_injections(void)
{
  while (st.count > 0) {
    pending_t *p = &st.pending[st.head];
    if (!dw1000_bus_inject(p->frame, p->len, p->rx_ticks)) {
      app_n.inject_waits++;
      return;
    }
    uint64_t now = usecTimestamp();
    st.have_ref = true;
    st.ref_ticks = p->rx_ticks;
    st.ref_us = now;
    app_n.injected++;
    app_glue_uwb_event(p->frame, p->len, now);
    st.head = (uint8_t)((st.head + 1u) % PENDING_MAX);
    st.count--;
    uint8_t own[LINK_FRAME_MAX];
    size_t n = app_glue_p2p_tx(now, own, sizeof(own));
    if (n != 0) {
      uint64_t tx_us = now + TX_DELAY_US;
      send_tx(own, n, ticks_at(tx_us), tx_us);
    }
    taskYIELD();
  }
}

static void poll_upstream(void)
{
  uint8_t frame[LINK_FRAME_MAX];
  uint64_t tx_ticks = 0;
  size_t n = dw1000_bus_take_tx(frame, sizeof(frame), &tx_ticks);
  if (n != 0) {
    send_tx(frame, n, tx_ticks & MASK40, us_at(tx_ticks & MASK40));
  }
  link_setpoint_t sp;
  if (setpoint_capture_latest(&sp) && sp.sp_seq != st.sp_sent) {
    st.sp_sent = sp.sp_seq;
    if ((st.streams & LINK_CAP_SETPOINT) != 0) {
      link_tx_setpoint(&st.tx, &sp);
    }
  }
}

/* hil.stallMs: the link task sleeps this long once, then reads it as 0 again. A fault to inject on
 * purpose: frames the bench sends meanwhile overflow the app channel's 10 slots, and the overflow
 * must come back upstream as ERROR QUEUE_FULL (tests/firmware/test_cf_hostapp.py, and on a
 * Crazyflie the same param). */
static uint16_t stall_ms;

static void stall_if_asked(void)
{
  const uint16_t ms = stall_ms;
  if (ms != 0u) {
    stall_ms = 0u;
    app_n.stalls++;
    vTaskDelay(M2T(ms));
  }
}

void appMain(void)
{
  st.radio_id = (uint8_t)(configblockGetRadioAddress() & 0xFFu);
  imu_plant_seed(&app_imu, (uint32_t)configblockGetRadioAddress());
  link_rx_init(&st.rx);
  link_tx_init(&st.tx, emit, NULL);
  rtt_link_init(&rtt, &_SEGGER_RTT, rtt_up, RTT_UP_SIZE, rtt_down, RTT_DOWN_SIZE);
  app_glue_init(st.radio_id);
  for (uint32_t loop = 0;; loop++) {
    uint8_t pkt[APPCHANNEL_MTU];
    size_t n = appchannelReceiveDataPacket(pkt, sizeof(pkt), RX_WAIT_MS);
    if (appchannelHasOverflowOccurred()) {
      app_n.overflows++;
      link_err_t e = {LINK_E_QUEUE_FULL, 0u, st.rx.expected, 0u};
      report(&e);
    }
    if (n != 0) {
      handle_packet(pkt, n, false);
    }
    pump_injections();
    while (st.count < PENDING_MAX && (n = rtt_link_take(&rtt, pkt)) != 0) {
      handle_packet(pkt, n, true);
      pump_injections();
    }
    if (st.have_ref) {
      dw1000_bus_set_time(ticks_at(usecTimestamp()));
    }
    poll_upstream();
    stall_if_asked();
    if (loop % STACK_CHECK_EVERY == 0u) {
      stack_free_words = (uint32_t)uxTaskGetStackHighWaterMark(NULL);
    }
  }
}

LOG_GROUP_START(hil)
LOG_ADD(LOG_UINT32, overflows, &app_n.overflows)
LOG_ADD(LOG_UINT32, linkErrors, &app_n.link_errors)
LOG_ADD(LOG_UINT32, injected, &app_n.injected)
LOG_ADD(LOG_UINT32, injectWaits, &app_n.inject_waits)
LOG_ADD(LOG_UINT32, queueFull, &app_n.queue_full)
LOG_ADD(LOG_UINT32, upDropped, &app_n.up_dropped)
LOG_ADD(LOG_UINT32, txUp, &app_n.tx_up)
LOG_ADD(LOG_UINT32, txLost, &app_n.tx_lost)
LOG_ADD(LOG_UINT32, txBad, &app_n.tx_bad)
LOG_ADD(LOG_UINT32, spCaptured, &app_n.sp_captured)
LOG_ADD(LOG_UINT32, spOther, &app_n.sp_other)
LOG_ADD(LOG_UINT32, motorCalls, &app_n.motor_calls)
LOG_ADD(LOG_UINT32, ignored, &app_n.ignored)
LOG_ADD(LOG_UINT32, stackFree, &stack_free_words)
LOG_ADD(LOG_UINT32, plantStates, &app_imu.states)
LOG_ADD(LOG_UINT32, plantRefused, &app_imu.refused)
LOG_ADD(LOG_UINT32, imuSynth, &app_imu.synth_samples)
LOG_ADD(LOG_UINT32, imuReal, &app_imu.real_samples)
LOG_ADD(LOG_UINT32, sensStackFree, &app_n.sensors_stack_free)
LOG_ADD(LOG_UINT32, stalls, &app_n.stalls)
LOG_GROUP_STOP(hil)

PARAM_GROUP_START(hil)
PARAM_ADD(PARAM_UINT16, stallMs, &stall_ms)
PARAM_GROUP_STOP(hil)
