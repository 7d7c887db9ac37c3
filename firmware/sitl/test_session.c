/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Sessions (session.h): the first source owns the session, every other one is foreign and
 * counted, a silent owner's session expires (wall time, any mode), the refusal a foreign connect
 * request gets and its turn when the session ends, and what the end of a session resets in the SITL (sitl_link_lost). */
#include <string.h>

#include "link_test.h"
#include "session.h"
#include "sitl.h"

#define LOCALHOST 0x7F000001u

static crtp_packet_t packet(uint8_t port, uint8_t channel, uint8_t first)
{
  crtp_packet_t pk;
  crtp_init(&pk, port, channel);
  pk.data[0] = first;
  pk.size = 1;
  return pk;
}

static void test_owner_and_foreign(void)
{
  sitl_session_t s;
  sitl_session_init(&s);
  sitl_peer_t a = {LOCALHOST, 40000}, b = {LOCALHOST, 40001}, c = {0x7F000002u, 40000};
  crtp_packet_t reset = packet(CRTP_PORT_LOG, 1, 0x05);
  crtp_packet_t echo = packet(CRTP_PORT_LINK, 0, 0x00);
  CHECK_EQ(sitl_session_deadline(&s, 1000), UINT64_MAX);
  CHECK_EQ(sitl_session_accept(&s, a, &echo, 100), SITL_FROM_NEW_OWNER);
  CHECK_EQ(s.started, 1);
  CHECK_EQ(sitl_session_accept(&s, a, &reset, 200), SITL_FROM_OWNER);
  CHECK_EQ(sitl_session_accept(&s, b, &reset, 300), SITL_FROM_FOREIGN); /* same address, other port */
  CHECK_EQ(sitl_session_accept(&s, c, &echo, 300), SITL_FROM_FOREIGN);  /* same port, other address */
  CHECK_EQ(s.foreign_dropped, 2);
  CHECK(!s.held);
  /* foreign traffic does not keep the session alive */
  CHECK_EQ(sitl_session_deadline(&s, 1000), 1200);
  CHECK(!sitl_session_expire(&s, 1200, 1000));
  CHECK(s.active);
  CHECK(sitl_session_expire(&s, 1201, 1000));
  CHECK(!s.active);
  CHECK(!sitl_session_expire(&s, 5000, 1000)); /* already over */
  sitl_peer_t peer;
  crtp_packet_t pk;
  CHECK(!sitl_session_take_held(&s, 5000, &peer, &pk)); /* nothing held */
  /* the next client owns a new session; the count of foreign packets carries on */
  CHECK_EQ(sitl_session_accept(&s, b, &reset, 6000), SITL_FROM_NEW_OWNER);
  CHECK_EQ(sitl_session_accept(&s, a, &reset, 6001), SITL_FROM_FOREIGN);
  CHECK_EQ(s.started, 2);
  CHECK_EQ(s.foreign_dropped, 3);
  /* a wall clock that steps back never expires a session, a deadline never wraps */
  CHECK(!sitl_session_expire(&s, 10, 1000));
  CHECK_EQ(sitl_session_deadline(&s, UINT64_MAX - 10), UINT64_MAX);
}

static void test_held_connect(void)
{
  sitl_session_t s;
  sitl_session_init(&s);
  sitl_peer_t a = {LOCALHOST, 40000}, b = {LOCALHOST, 40001}, c = {LOCALHOST, 40002};
  crtp_packet_t source = packet(CRTP_PORT_LINK, 1, 0x00);
  sitl_peer_t peer;
  crtp_packet_t pk;
  CHECK_EQ(sitl_session_accept(&s, a, &source, 0), SITL_FROM_NEW_OWNER); /* a connect, no session: served */
  CHECK(!s.held);
  CHECK_EQ(sitl_session_accept(&s, b, &source, 10), SITL_FROM_FOREIGN_CONNECT);
  CHECK_EQ(sitl_session_accept(&s, c, &source, 20), SITL_FROM_FOREIGN_CONNECT); /* the latest is held */
  CHECK_EQ(s.foreign_dropped, 2);
  CHECK(!sitl_session_take_held(&s, 30, &peer, &pk)); /* the session is live */
  CHECK_EQ(sitl_session_accept(&s, a, &source, 500), SITL_FROM_OWNER);
  CHECK(sitl_session_expire(&s, 1501, 1000));
  CHECK(sitl_session_take_held(&s, 1501, &peer, &pk));
  CHECK(s.active && s.owner.port == 40002 && peer.port == 40002 && peer.addr == LOCALHOST);
  CHECK(pk.port == CRTP_PORT_LINK && pk.channel == 1 && pk.size == 1);
  CHECK_EQ(s.started, 2);
  CHECK(!s.held);
  CHECK_EQ(sitl_session_deadline(&s, 1000), 2501);
  CHECK_EQ(sitl_session_accept(&s, c, &source, 1600), SITL_FROM_OWNER);
  CHECK_EQ(sitl_session_accept(&s, b, &source, 1700), SITL_FROM_FOREIGN_CONNECT);
  /* a held client that comes back on its own once the session is free is served as a new owner,
   * and its held request is dropped */
  CHECK(sitl_session_expire(&s, 2601, 1000));
  CHECK_EQ(sitl_session_accept(&s, b, &source, 2602), SITL_FROM_NEW_OWNER);
  CHECK(!s.held);
}

static void test_refusal(void)
{
  sitl_session_t s;
  crtp_packet_t out[SITL_REFUSAL_PACKETS];
  sitl_session_init(&s);
  CHECK_EQ(sitl_session_refusal(&s, out), 0);
  sitl_peer_t owner = {LOCALHOST, 54321};
  crtp_packet_t any = packet(CRTP_PORT_LINK, 0, 0);
  (void)sitl_session_accept(&s, owner, &any, 0);
  size_t n = sitl_session_refusal(&s, out);
  CHECK_EQ(n, 2);
  char text[2 * CRTP_MAX_DATA + 1];
  size_t len = 0;
  for (size_t i = 0; i < n; i++) {
    CHECK_EQ(out[i].port, CRTP_PORT_CONSOLE);
    CHECK_EQ(out[i].channel, 0);
    memcpy(&text[len], out[i].data, out[i].size);
    len += out[i].size;
  }
  text[len] = '\0';
  CHECK(strcmp(text, "cf-sitl busy: session owned by 127.0.0.1:54321\n") == 0);
  CHECK_EQ(out[0].size, CRTP_MAX_DATA);
  /* the longest address and port still fit */
  sitl_session_init(&s);
  sitl_peer_t widest = {0xFFFFFFFFu, 65535};
  (void)sitl_session_accept(&s, widest, &any, 0);
  n = sitl_session_refusal(&s, out);
  CHECK_EQ(n, 2);
  CHECK_EQ(out[0].size + out[1].size, strlen("cf-sitl busy: session owned by 255.255.255.255:65535\n"));
  CHECK(out[1].data[out[1].size - 1u] == '\n');
}

static void discard(void *ctx, const crtp_packet_t *pk)
{
  (void)ctx;
  (void)pk;
}

static sitl_t sitl;

static void test_link_lost(void)
{
  crtp_sink_t sink = {discard, NULL};
  CHECK_EQ(sitl_init(&sitl, 0x26, 1, sink), 0);
  CHECK(!sitl.session.active);
  /* a log block running, streams and lockstep on (as after a bench's HELLO) */
  crtp_packet_t pk;
  crtp_init(&pk, CRTP_PORT_LOG, 1);
  const uint8_t create[] = {0x06, 1, 0x07, 0, 0};
  const uint8_t start[] = {0x03, 1, 1};
  memcpy(pk.data, create, sizeof(create));
  pk.size = sizeof(create);
  sitl_handle(&sitl, &pk);
  memcpy(pk.data, start, sizeof(start));
  pk.size = sizeof(start);
  sitl_handle(&sitl, &pk);
  uint64_t due = 0;
  CHECK(sitl_log_next_due(&sitl.log, &due));
  sitl.lockstep = true;
  sitl.streams = LINK_CAP_TX_MIRROR | LINK_CAP_SETPOINT;
  sitl_link_lost(&sitl, false);
  CHECK(!sitl_log_next_due(&sitl.log, &due));
  CHECK_EQ(sitl.streams, 0);
  CHECK(!sitl.lockstep);
  sitl_link_lost(&sitl, true); /* a --lockstep server: the next client finds it frozen */
  CHECK(sitl.lockstep);
}

int main(void)
{
  test_owner_and_foreign();
  test_held_connect();
  test_refusal();
  test_link_lost();
  return LINK_TEST_EXIT("test_session");
}
