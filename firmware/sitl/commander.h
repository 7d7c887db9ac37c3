/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The flight ports of a standalone cf-sitl: the commander (port 3 legacy RPYT, port 7 generic
 * setpoints and meta commands), external position (port 6) and the high-level commander
 * (port 8), decoded and acted on by cf-sitl's own **standalone body**: a kinematic stand-in for
 * a plant, used only while no bench drives cf-sitl (no bench HELLO since the session started).
 * While a bench drives it, its plant is in charge: these packets are only counted
 * (sitl.crtpIgnored), and a bench HELLO retires the body. `hil sitl` (a user's client flying the
 * bench's plant) never sends them here: its CRTP proxy hands the flight ports to the bench's own
 * commander, whose high-level commander is Bitcraze's planner (docs/crtp_cflib.md §10).
 *
 * The body is not the Crazyflie's flight dynamics: it has no attitude, thrust or motors. It moves
 * as an ideal tracker of what it is told (docs/crtp_cflib.md §8, §9 for the packets):
 *   velocity world (type 8)  p' = v, yaw' = yaw rate (deg/s);
 *   hover (type 10)          xy velocity in the body (yaw) frame, z lags towards zDistance;
 *   position (type 7)        each axis lags towards the target, yaw jumps to the target;
 *   stop (type 0), legacy RPYT with zero thrust, notify-stop, HL stop: the body holds where it is;
 *   external position (6:0, 6:1 type 8 ext pose): the body jumps to the measured position;
 *   high level: takeoff, land, go_to (linear or not: always a linear profile here, a first cut,
 *     not Bitcraze's planner), start_trajectory (Bitcraze's poly4d pieces from the trajectory
 *     memory, evaluated as the firmware does; time scale, relative position; not reversed) and stop.
 * A lag is p <- target + (p - target) exp(-dt / tau), tau = SITL_BODY_TAU_S, exact for any step,
 * with velocity (target - p) / tau. The body starts at the drone's estimate when it activates.
 * It moves in steps of at most SITL_BODY_STEP_US, whenever cf-sitl's time advances (the path
 * length, sitl.bodyDist, is summed over those steps).
 * No supervisor watchdog: a body keeps its last command until told otherwise, or until its client
 * goes away (it then holds).
 *
 * Portable: no OS calls; time is an argument (DUT microseconds).
 */
#ifndef SITL_COMMANDER_H
#define SITL_COMMANDER_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "crtp.h"

#define SITL_CRTP_PORT_HL 8
#define SITL_BODY_TAU_S 0.3f
#define SITL_BODY_STEP_US 10000u  /* the body moves in steps of at most 10 ms (its path length's grain) */

typedef enum {
  SITL_BODY_HOLD = 0,
  SITL_BODY_VELOCITY,
  SITL_BODY_HOVER,
  SITL_BODY_POSITION,
  SITL_BODY_HL_LINEAR,
  SITL_BODY_HL_TRAJECTORY,
} sitl_body_mode_t;

/* The high-level commander's trajectory table (define_trajectory): the firmware's 31 entries. */
#define SITL_HL_TRAJECTORIES 31

typedef struct {
  bool defined;
  uint32_t offset;   /* bytes into the trajectory memory */
  uint8_t pieces;
} sitl_hl_traj_t;

typedef struct {
  bool active;             /* a flight command came while no bench drove cf-sitl */
  uint64_t t_us;           /* time of pos, vel, yaw */
  float pos[3], vel[3];    /* m, m/s, world frame */
  float yaw_deg;
  sitl_body_mode_t mode;
  float cmd[3];            /* velocity (velocity, hover xy), or target position (position, hover z) */
  float yaw_rate;          /* deg/s */
  /* high level: linear profile from -> to over [t0, t0 + duration], or a trajectory */
  float from[3], to[3];
  float from_yaw, to_yaw;
  uint64_t hl_t0_us;
  float hl_duration_s;
  uint8_t traj_id;
  float traj_timescale;
  float traj_shift[3];
  sitl_hl_traj_t traj[SITL_HL_TRAJECTORIES];
  float distance_m;        /* path length flown (sitl.bodyDist; external position jumps excluded) */
  uint32_t commands;       /* flight commands acted on (sitl.bodyCmds) */
  uint32_t refused;        /* flight commands not understood or not supported (sitl.bodyRefused) */
} sitl_body_t;

/* The body at rest, inactive. */
void sitl_body_init(sitl_body_t *b);
/* True if rx is on a flight port (3, 6, 7, 8). */
bool sitl_body_port(const crtp_packet_t *rx);
/* Acts on a flight packet at now_us; start is the drone's estimate, taken if the body was
 * inactive. traj_mem is the trajectory memory (start_trajectory reads its pieces). */
void sitl_body_handle(sitl_body_t *b, const crtp_packet_t *rx, uint64_t now_us, const float start[3],
                      const uint8_t *traj_mem, size_t traj_len);
/* The client went away: the body holds where it is, keeping its position, path length and
 * trajectories (a real Crazyflie's supervisor would cut its motors; the body has none). */
void sitl_body_link_lost(sitl_body_t *b);
/* Moves the body to now_us in steps of at most SITL_BODY_STEP_US (nothing if now_us is not later
 * than its time). */
void sitl_body_advance(sitl_body_t *b, const uint8_t *traj_mem, size_t traj_len, uint64_t now_us);

#endif
