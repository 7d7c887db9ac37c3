/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "session.h"

#include <string.h>

enum { LINK_CH_SOURCE = 1 };

static const char refusal_head[] = "cf-sitl busy: session owned by ";

void sitl_session_init(sitl_session_t *s)
{
  memset(s, 0, sizeof(*s));
}

static bool same_peer(sitl_peer_t a, sitl_peer_t b)
{
  return a.addr == b.addr && a.port == b.port;
}

/* A client's connect request: the link source request (15:1) that cflib's connect sends first. */
static bool is_connect(const crtp_packet_t *pk)
{
  return pk->port == CRTP_PORT_LINK && pk->channel == LINK_CH_SOURCE;
}

static void start(sitl_session_t *s, sitl_peer_t owner, uint64_t now_us)
{
  s->active = true;
  s->owner = owner;
  s->last_rx_us = now_us;
  s->started++;
  if (s->held && same_peer(s->held_peer, owner)) {
    s->held = false; /* its sender is served now */
  }
}

sitl_from_t sitl_session_accept(sitl_session_t *s, sitl_peer_t from, const crtp_packet_t *pk, uint64_t now_us)
{
  if (!s->active) {
    start(s, from, now_us);
    return SITL_FROM_NEW_OWNER;
  }
  if (!same_peer(from, s->owner)) {
    s->foreign_dropped++;
    if (!is_connect(pk)) {
      return SITL_FROM_FOREIGN;
    }
    s->held = true;
    s->held_peer = from;
    s->held_pk = *pk;
    return SITL_FROM_FOREIGN_CONNECT;
  }
  s->last_rx_us = now_us;
  return SITL_FROM_OWNER;
}

bool sitl_session_expire(sitl_session_t *s, uint64_t now_us, uint64_t timeout_us)
{
  if (!s->active || now_us <= s->last_rx_us || now_us - s->last_rx_us <= timeout_us) {
    return false;
  }
  s->active = false;
  return true;
}

uint64_t sitl_session_deadline(const sitl_session_t *s, uint64_t timeout_us)
{
  if (!s->active) {
    return UINT64_MAX;
  }
  return s->last_rx_us > UINT64_MAX - timeout_us ? UINT64_MAX : s->last_rx_us + timeout_us;
}

bool sitl_session_take_held(sitl_session_t *s, uint64_t now_us, sitl_peer_t *peer, crtp_packet_t *pk)
{
  if (s->active || !s->held) {
    return false;
  }
  *peer = s->held_peer;
  *pk = s->held_pk;
  start(s, *peer, now_us);
  return true;
}

/* Decimal digits of v at out; returns how many. */
static size_t put_decimal(char *out, uint32_t v)
{
  char rev[10];
  size_t n = 0;
  do {
    rev[n++] = (char)('0' + v % 10u);
    v /= 10u;
  } while (v != 0u);
  for (size_t i = 0; i < n; i++) {
    out[i] = rev[n - 1u - i];
  }
  return n;
}

size_t sitl_session_refusal(const sitl_session_t *s, crtp_packet_t out[SITL_REFUSAL_PACKETS])
{
  if (!s->active) {
    return 0;
  }
  /* head (31) + "255.255.255.255" (15) + ":65535" (6) + "\n" = 53 <= 2 x 30 */
  char text[SITL_REFUSAL_PACKETS * CRTP_MAX_DATA];
  size_t n = sizeof(refusal_head) - 1u;
  memcpy(text, refusal_head, n);
  for (unsigned shift = 24;; shift -= 8u) {
    n += put_decimal(&text[n], (s->owner.addr >> shift) & 0xFFu);
    if (shift == 0u) {
      break;
    }
    text[n++] = '.';
  }
  text[n++] = ':';
  n += put_decimal(&text[n], s->owner.port);
  text[n++] = '\n';
  size_t count = 0;
  for (size_t at = 0; at < n; at += CRTP_MAX_DATA) {
    crtp_packet_t *pk = &out[count++];
    crtp_init(pk, CRTP_PORT_CONSOLE, 0);
    pk->size = (uint8_t)(n - at < CRTP_MAX_DATA ? n - at : CRTP_MAX_DATA);
    memcpy(pk->data, &text[at], pk->size);
  }
  return count;
}
