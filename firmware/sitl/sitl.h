/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The SITL Crazyflie without its sockets: the CRTP dispatcher (every port cflib 0.1.34 uses),
 * the log and param subsystems over the drone's variables (sitl_vars.c), the bench link
 * (app channel, firmware/LINK_FRAMES.md) and the scheduler that runs every timed event in
 * timestamp order. The UDP server (main.c) feeds it datagrams and, in real time, the clock.
 *
 * Time: s->now_us is DUT time in microseconds. In real time the server advances it from
 * CLOCK_MONOTONIC before every packet (sitl_run_until). In lockstep (after a HELLO with the
 * lockstep flag) only ADVANCE frames move it; nothing here reads a clock.
 *
 * Reported CRTP protocol version: 12, the current stock firmware's (the real-Crazyflie DUT runs
 * it), so cflib takes the same paths against the SITL as against hardware: TOC v2 (>= 4), the
 * non-legacy generic setpoints (> 8), misc v2 param commands (>= 11), supervisor port (>= 12).
 */
#ifndef SITL_SITL_H
#define SITL_SITL_H

#include <stdbool.h>
#include <stdint.h>

#include "commander.h"
#include "crtp.h"
#include "drone.h"
#include "evqueue.h"
#include "linkframe.h"
#include "logsys.h"
#include "memsys.h"
#include "paramsys.h"
#include "session.h"

#define SITL_PROTOCOL_VERSION 12
#define SITL_FIRMWARE_TAG "cf-sitl 1"
#define SITL_DEVICE_TYPE "SITL"
#define SITL_LINK_CAPS                                                                        \
  (LINK_CAP_LOCKSTEP | LINK_CAP_UWB_RX | LINK_CAP_TABLE | LINK_CAP_IDEAL_POS | LINK_CAP_TX_MIRROR | \
   LINK_CAP_SETPOINT | LINK_CAP_PLANT_STATE)

typedef struct {
  uint32_t crtp_rx;        /* CRTP packets handled */
  uint32_t crtp_ignored;   /* accepted without effect: flight ports (3, 6, 7, 8) while a bench drives
                              cf-sitl, console input, unknown ports */
  uint32_t link_errors;    /* ERROR frames sent since start */
  uint32_t queue_full;     /* injected events dropped on a full queue since start */
} sitl_counters_t;

/* Standard Crazyflie log and param values that cf-sitl has no subsystem for, kept so that cflib's
 * stock examples find them (sitl_vars.c): the attitude and rate PID gains (the firmware's
 * defaults, platform_defaults_cf2.h; writable and read back, driving nothing: the SITL has no
 * attitude control), stabilizer.estimator and .controller (the firmware's selectors; writes are
 * stored and read back, cf-sitl keeps its one estimator) and pm.vbat (a constant nominal battery). */
typedef struct {
  float pid_attitude[12];  /* roll, pitch, yaw: kp, ki, kd, kff */
  float pid_rate[12];
  uint8_t estimator, controller;
  float vbat;
} sitl_std_t;

#define SITL_NOMINAL_VBAT 3.7f  /* V: a LiPo cell's nominal voltage, constant */
#define SITL_ESTIMATOR_KALMAN 2u

typedef struct {
  uint64_t now_us;
  bool lockstep;
  uint64_t window_base_us;
  uint16_t streams;        /* upstream streams the bench asked for (caps bits 4, 5) */
  /* counters since the last HELLO, reported in ACK */
  uint32_t frames, frames_crc, tx_since_hello;
  bool armed;              /* supervisor */
  bool bench;              /* a bench HELLO came this session: its plant drives the DUT, not the body */
  fc_setpoint_t setpoint;  /* latest setpoint issued (zero before the first): ctrltarget.*, fc.v* */
  fc_rate_t tdoa_rates[7]; /* tdoaEngine.st* rates, fed from the engine's counts */
  sitl_counters_t n;
  sitl_session_t session;  /* who is served (session.h); the server (main.c) keeps it */
  sitl_drone_t drone;
  sitl_body_t body;        /* the standalone body (commander.h): flight commands without a bench */
  sitl_mem_t mem;          /* the memory port (memsys.h) */
  sitl_std_t std;
  sitl_log_t log;
  sitl_param_t param;
  sitl_evq_t queue;
  link_rx_t link_rx;
  link_tx_t link_tx;
  crtp_sink_t out;
} sitl_t;

/* 0 on success; non-zero if a log or param table row is invalid (a build error). */
int sitl_init(sitl_t *s, uint8_t radio_id, uint32_t seed, crtp_sink_t out);
/* Handles one CRTP packet at s->now_us. */
void sitl_handle(sitl_t *s, const crtp_packet_t *rx);
/* Handles every timed event up to t_us in timestamp order, then sets now to t_us. */
void sitl_run_until(sitl_t *s, uint64_t t_us);
/* stateEstimate: the standalone body's position and velocity while it is active, else the drone's
 * estimate (both at s->now_us). */
const float *sitl_shown_pos(sitl_t *s, uint64_t now_us);
const float *sitl_shown_vel(sitl_t *s, uint64_t now_us);
/* Earliest timed event (log block, radio event, queued injection). */
uint64_t sitl_next_due(const sitl_t *s);
/* The session's client went away (session.h): log blocks are deleted, as the firmware does when
 * its link drops, the upstream streams stop, and lockstep is set as given (the server's start
 * mode), so the next client finds cf-sitl as it started, but for the standalone body, which holds where
 * it is (sitl_body_link_lost). */
void sitl_link_lost(sitl_t *s, bool lockstep);

#endif
