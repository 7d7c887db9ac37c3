/* SPDX-License-Identifier: GPL-3.0-or-later */
/* CRTP packets as the Crazyflie firmware and cflib 0.1.34 exchange them (docs/crtp_cflib.md §1).
 * Header byte: port = bits 7-4, channel = bits 1-0; bits 3-2 are link bits that cflib sets and
 * the firmware leaves 0, so they are ignored on receive and sent as 0. Payload <= 30 bytes. */
#ifndef SITL_CRTP_H
#define SITL_CRTP_H

#include <stdbool.h>
#include <stdint.h>

#define CRTP_MAX_DATA 30u

enum {
  CRTP_PORT_CONSOLE = 0,
  CRTP_PORT_PARAM = 2,
  CRTP_PORT_SETPOINT = 3,
  CRTP_PORT_MEM = 4,
  CRTP_PORT_LOG = 5,
  CRTP_PORT_LOCALIZATION = 6,
  CRTP_PORT_SETPOINT_GENERIC = 7,
  CRTP_PORT_SUPERVISOR = 9,
  CRTP_PORT_PLATFORM = 13,
  CRTP_PORT_LINK = 15,
};

typedef struct {
  uint8_t port;     /* 0..15 */
  uint8_t channel;  /* 0..3 */
  uint8_t size;     /* payload bytes, 0..CRTP_MAX_DATA */
  uint8_t data[CRTP_MAX_DATA];
} crtp_packet_t;

/* Where replies and unsolicited packets go (the UDP server, or a test's capture buffer). */
typedef void (*crtp_send_fn)(void *ctx, const crtp_packet_t *pk);

typedef struct {
  crtp_send_fn fn;
  void *ctx;
} crtp_sink_t;

static inline void crtp_send(const crtp_sink_t *sink, const crtp_packet_t *pk)
{
  sink->fn(sink->ctx, pk);
}

static inline uint8_t crtp_header(uint8_t port, uint8_t channel)
{
  return (uint8_t)(((port & 0x0Fu) << 4) | (channel & 0x03u));
}

/* A null packet (header & 0xF3 == 0xF3, i.e. port 15 channel 3: cflib's 0xFF scan probe). */
static inline bool crtp_header_is_null(uint8_t header)
{
  return (header & 0xF3u) == 0xF3u;
}

static inline void crtp_init(crtp_packet_t *pk, uint8_t port, uint8_t channel)
{
  pk->port = port;
  pk->channel = channel;
  pk->size = 0;
}

#endif
