/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Who cf-sitl serves: one session at a time, owned by the client (IPv4 address and UDP port) whose
 * non-null CRTP packet found cf-sitl free. While a session is live, every other source is foreign:
 * its packets are dropped and counted (log variable sitl.foreignDropped) and never reach the
 * Crazyflie, so neither a log RESET nor a lockstep HELLO from another socket has any effect. A
 * foreign link source request (15:1, the first packet cflib's connect sends, once: cflib never
 * resends on UDP) is answered at once with the refusal of sitl_session_refusal, and held: when the
 * session ends, the latest held request's sender owns the next session and its request is
 * answered then, so a client that connects just after another disconnected, or while another is
 * connected, waits for its turn instead of hanging. Null packets (cflib's scan probe) are answered
 * to anyone by the server and are no part of a session.
 *
 * Under `hil sitl` the bench owns the session for the whole run and multiplexes the user's client
 * on it through its CRTP proxy, which keeps these same rules for the user (docs/crtp_cflib.md §10).
 *
 * A session ends when its owner has been silent for the server's timeout (a connected cflib sends
 * an echo ping every 0.1 s; closing its link sends nothing more). Times are the server's wall
 * clock in microseconds, never DUT time, so lockstep (where DUT time stands still) expires too.
 */
#ifndef SITL_SESSION_H
#define SITL_SESSION_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "crtp.h"

typedef struct {
  uint32_t addr; /* IPv4 address, host byte order */
  uint16_t port; /* UDP port, host byte order */
} sitl_peer_t;

typedef enum {
  SITL_FROM_OWNER = 0,     /* the session's owner: handle the packet */
  SITL_FROM_NEW_OWNER = 1, /* no session was live: the sender owns a new one; handle the packet */
  SITL_FROM_FOREIGN = 2,   /* another source while a session is live: dropped (counted) */
  SITL_FROM_FOREIGN_CONNECT = 3, /* a foreign connect request: counted, held; send the refusal */
} sitl_from_t;

typedef struct {
  bool active;
  sitl_peer_t owner;
  uint64_t last_rx_us;      /* wall time of the owner's latest packet */
  uint32_t foreign_dropped; /* packets from sources other than the owner, since start (held ones too) */
  uint32_t started;         /* sessions begun since start */
  bool held;                /* a foreign connect request waits for the session to end */
  sitl_peer_t held_peer;
  crtp_packet_t held_pk;
} sitl_session_t;

void sitl_session_init(sitl_session_t *s);
/* Classifies a non-null packet from `from` received at wall time now_us: counts it if foreign,
 * holds it if it is a foreign connect request (replacing an older held one). */
sitl_from_t sitl_session_accept(sitl_session_t *s, sitl_peer_t from, const crtp_packet_t *pk, uint64_t now_us);
/* Ends the session if its owner has been silent for more than timeout_us; true if it ended now. */
bool sitl_session_expire(sitl_session_t *s, uint64_t now_us, uint64_t timeout_us);
/* With no session live and a connect request held: its sender owns a new session from now_us,
 * *peer and *pk are the sender and the request (to be handled now); true. Else false. */
bool sitl_session_take_held(sitl_session_t *s, uint64_t now_us, sitl_peer_t *peer, crtp_packet_t *pk);
/* Wall time after which the live session expires; UINT64_MAX when none is live. */
uint64_t sitl_session_deadline(const sitl_session_t *s, uint64_t timeout_us);
/* The refusal for a foreign connect request: console packets (port 0, channel 0, as the
 * firmware's console text) reading "cf-sitl busy: session owned by A.B.C.D:PORT\n". Fills out[]
 * and returns how many packets (at most SITL_REFUSAL_PACKETS); 0 when no session is live. */
#define SITL_REFUSAL_PACKETS 2u
size_t sitl_session_refusal(const sitl_session_t *s, crtp_packet_t out[SITL_REFUSAL_PACKETS]);

#endif
