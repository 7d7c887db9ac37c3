/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cf-sitl: a SITL Crazyflie on UDP, one CRTP packet per datagram (cflib's udp:// driver).
 *
 *   cf-sitl [--port N] [--radio-id 0xNN] [--seed N] [--lockstep] [--exit-on-stdin-eof]
 *
 * Binds 127.0.0.1 only, port 19850 by default (cflib's scan range is 19850-19859); --port 0
 * takes a free port. When ready it prints one line on stdout and flushes it:
 *     cf-sitl ready udp://127.0.0.1:<port> radio-id 0x<id>
 * --exit-on-stdin-eof: cf-sitl polls its stdin and exits (code 0) when it reads end of file, so
 * a parent that holds the pipe's write end (the bench) takes cf-sitl with it however it dies,
 * SIGKILL included. Bytes read from stdin are ignored.
 *
 * Sessions (session.h): the first non-null packet while no session is live makes its source
 * (address and port) the session's owner; replies and unsolicited packets (log data, link frames)
 * go to the owner only. Packets from any other source are dropped and counted
 * (sitl.foreignDropped); a foreign connect request (15:1) is answered with a console line
 * "cf-sitl busy: session owned by 127.0.0.1:<port>" and held: the latest one held is served when
 * the session ends. A null packet (cflib's one-byte 0xFF scan probe) from anyone is answered with
 * a null packet and touches no session. The session ends when its owner has been silent for 1 s
 * in real time, 10 s in lockstep (a connected cflib sends an echo ping every 0.1 s): its log
 * blocks are deleted (the firmware drops them with its link), upstream streams stop, and cf-sitl
 * returns to its start mode (real time, or frozen with --lockstep) for the next client (the held
 * connect request's sender, if any).
 *
 * Real time (default): DUT time is CLOCK_MONOTONIC since start.
 * --lockstep starts frozen at DUT time 0 (as if a lockstep HELLO had come first), so that a lockstep
 * run does not depend on how long the bench took to connect: the same inputs give the same run.
 * Lockstep (after a HELLO with the lockstep flag from the session's owner): only ADVANCE frames
 * move DUT time. The loop reads the wall clock only to expire a silent session, which never
 * happens while the bench's cflib is connected; the other clock read is the thread CPU time that
 * measures the law's execution time (the fc.afc and fc.ral logs); neither affects a live run.
 */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <inttypes.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "sitl.h"

#define DEFAULT_PORT 19850
#define DEFAULT_RADIO_ID 0x26
#define SESSION_TIMEOUT_US 1000000u           /* real time: the firmware's link timeout */
#define LOCKSTEP_SESSION_TIMEOUT_US 10000000u /* lockstep: a bench stalled by load keeps its run */
#define MAX_LOG_LAG_US 1000000u

typedef struct {
  int fd;
  struct sockaddr_in client; /* the session's owner (valid while sitl.session.active) */
  socklen_t client_len;
  bool start_lockstep;       /* --lockstep: the mode a new session finds */
  bool exit_on_stdin_eof;
} server_t;

static sitl_t sitl;
static server_t server;

/* A datagram the kernel refuses is lost, as a packet the firmware's full TX queue drops. */
static void send_to(const server_t *srv, const struct sockaddr_in *to, socklen_t to_len, const crtp_packet_t *pk)
{
  uint8_t buf[1 + CRTP_MAX_DATA];
  buf[0] = crtp_header(pk->port, pk->channel);
  memcpy(&buf[1], pk->data, pk->size);
  (void)sendto(srv->fd, buf, 1u + pk->size, 0, (const struct sockaddr *)to, to_len);
}

static void send_to_client(void *ctx, const crtp_packet_t *pk)
{
  server_t *srv = ctx;
  if (sitl.session.active) {
    send_to(srv, &srv->client, srv->client_len, pk);
  }
}

static uint64_t monotonic_us(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

static uint32_t cpu_ns(void *ctx)
{
  (void)ctx;
  struct timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return (uint32_t)((uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec);
}

static int parse_uint(const char *text, unsigned long max, unsigned long *out)
{
  char *end = NULL;
  errno = 0;
  unsigned long v = strtoul(text, &end, 0);
  if (errno != 0 || end == text || *end != '\0' || v > max || text[0] == '-') {
    return -1;
  }
  *out = v;
  return 0;
}

static void usage(FILE *f)
{
  fprintf(f, "usage: cf-sitl [--port N (0..65535, 0 = any free)] [--radio-id 0xNN] [--seed N] [--lockstep]\n"
             "              [--exit-on-stdin-eof]\n");
}

static int parse_args(int argc, char **argv, unsigned long *port, unsigned long *radio_id, unsigned long *seed,
                      server_t *srv)
{
  for (int i = 1; i < argc; i++) {
    const char *opt = argv[i];
    if (strcmp(opt, "--help") == 0) {
      usage(stdout);
      exit(0);
    }
    if (strcmp(opt, "--lockstep") == 0) {
      srv->start_lockstep = true;
      continue;
    }
    if (strcmp(opt, "--exit-on-stdin-eof") == 0) {
      srv->exit_on_stdin_eof = true;
      continue;
    }
    unsigned long *dst = strcmp(opt, "--port") == 0       ? port
                         : strcmp(opt, "--radio-id") == 0 ? radio_id
                         : strcmp(opt, "--seed") == 0     ? seed
                                                          : NULL;
    unsigned long max = dst == port ? 65535ul : dst == radio_id ? 255ul : 0xFFFFFFFFul;
    if (dst == NULL) {
      fprintf(stderr, "cf-sitl: unknown option '%s'\n", opt);
      usage(stderr);
      return -1;
    }
    if (i + 1 >= argc || parse_uint(argv[i + 1], max, dst) != 0) {
      fprintf(stderr, "cf-sitl: %s needs an integer in 0..%lu\n", opt, max);
      return -1;
    }
    i++;
  }
  return 0;
}

static int open_socket(server_t *srv, unsigned long port)
{
  srv->fd = socket(AF_INET, SOCK_DGRAM, 0);
  if (srv->fd < 0) {
    perror("cf-sitl: socket");
    return -1;
  }
  struct sockaddr_in addr;
  memset(&addr, 0, sizeof(addr));
  addr.sin_family = AF_INET;
  addr.sin_port = htons((uint16_t)port);
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof(addr);
  if (bind(srv->fd, (struct sockaddr *)&addr, sizeof(addr)) != 0 ||
      getsockname(srv->fd, (struct sockaddr *)&addr, &len) != 0) {
    fprintf(stderr, "cf-sitl: cannot bind 127.0.0.1:%lu: %s\n", port, strerror(errno));
    return -1;
  }
  return ntohs(addr.sin_port);
}

static sitl_peer_t peer_of(const struct sockaddr_in *from)
{
  sitl_peer_t p = {ntohl(from->sin_addr.s_addr), ntohs(from->sin_port)};
  return p;
}

static void set_client(server_t *srv, sitl_peer_t peer)
{
  memset(&srv->client, 0, sizeof(srv->client));
  srv->client.sin_family = AF_INET;
  srv->client.sin_addr.s_addr = htonl(peer.addr);
  srv->client.sin_port = htons(peer.port);
  srv->client_len = sizeof(srv->client);
}

/* Handles one datagram received at wall time now_us. */
static void handle_datagram(server_t *srv, const uint8_t *buf, size_t n, const struct sockaddr_in *from,
                            socklen_t from_len, uint64_t now_us)
{
  if (n == 0 || n > 1u + CRTP_MAX_DATA) {
    return; /* not a CRTP packet */
  }
  if (crtp_header_is_null(buf[0])) {
    crtp_packet_t null_pk;
    crtp_init(&null_pk, CRTP_PORT_LINK, 3);
    send_to(srv, from, from_len, &null_pk);
    return;
  }
  crtp_packet_t pk;
  pk.port = (uint8_t)(buf[0] >> 4);
  pk.channel = (uint8_t)(buf[0] & 0x03u);
  pk.size = (uint8_t)(n - 1u);
  memcpy(pk.data, &buf[1], pk.size);
  sitl_peer_t peer = peer_of(from);
  switch (sitl_session_accept(&sitl.session, peer, &pk, now_us)) {
    case SITL_FROM_FOREIGN:
      return;
    case SITL_FROM_FOREIGN_CONNECT: {
      crtp_packet_t refusal[SITL_REFUSAL_PACKETS];
      size_t count = sitl_session_refusal(&sitl.session, refusal);
      for (size_t i = 0; i < count; i++) {
        send_to(srv, from, from_len, &refusal[i]);
      }
      return;
    }
    case SITL_FROM_NEW_OWNER:
      set_client(srv, peer);
      break;
    case SITL_FROM_OWNER:
      break;
  }
  sitl_handle(&sitl, &pk);
}

/* Reads stdin (--exit-on-stdin-eof); false on end of file or a read error. */
static bool stdin_open(void)
{
  uint8_t buf[256];
  ssize_t n = read(STDIN_FILENO, buf, sizeof(buf));
  return n > 0 || (n < 0 && (errno == EINTR || errno == EAGAIN));
}

int main(int argc, char **argv)
{
  unsigned long port = DEFAULT_PORT, radio_id = DEFAULT_RADIO_ID, seed = 1;
  if (parse_args(argc, argv, &port, &radio_id, &seed, &server) != 0) {
    return 2;
  }
  int bound = open_socket(&server, port);
  if (bound < 0) {
    return 1;
  }
  crtp_sink_t sink = {send_to_client, &server};
  if (sitl_init(&sitl, (uint8_t)radio_id, (uint32_t)seed, sink) != 0) {
    fprintf(stderr, "cf-sitl: invalid log/param table (sitl_vars.c)\n");
    return 1;
  }
  fc_set_exec_clock(&sitl.drone.core, cpu_ns, NULL, 1000.0f);
  sitl.lockstep = server.start_lockstep;
  printf("cf-sitl ready udp://127.0.0.1:%d radio-id 0x%02lx\n", bound, radio_id);
  fflush(stdout);

  uint64_t clock_offset = 0 - monotonic_us(); /* DUT time = monotonic + offset, 0 at start */
  bool was_lockstep = false;
  for (;;) {
    uint64_t wall = monotonic_us();
    uint64_t session_timeout = sitl.lockstep ? LOCKSTEP_SESSION_TIMEOUT_US : SESSION_TIMEOUT_US;
    uint64_t wait_us = UINT64_MAX;
    if (!sitl.lockstep) {
      if (was_lockstep) {
        clock_offset = sitl.now_us - wall; /* back to real time: time continues */
      }
      uint64_t now = wall + clock_offset;
      sitl_log_resync(&sitl.log, now, MAX_LOG_LAG_US);
      sitl_run_until(&sitl, now);
      uint64_t due = sitl_next_due(&sitl);
      wait_us = due > sitl.now_us ? due - sitl.now_us : 0;
      wait_us = wait_us > SESSION_TIMEOUT_US ? SESSION_TIMEOUT_US : wait_us; /* a bounded poll */
    }
    was_lockstep = sitl.lockstep;
    if (sitl_session_expire(&sitl.session, wall, session_timeout)) {
      sitl_link_lost(&sitl, server.start_lockstep);
      sitl_peer_t peer;
      crtp_packet_t held;
      if (sitl_session_take_held(&sitl.session, wall, &peer, &held)) {
        set_client(&server, peer);
        sitl_handle(&sitl, &held);
      }
      continue;
    }
    uint64_t deadline = sitl_session_deadline(&sitl.session, session_timeout);
    if (deadline != UINT64_MAX) {
      uint64_t to_deadline = deadline > wall ? deadline - wall + 1u : 1u;
      wait_us = to_deadline < wait_us ? to_deadline : wait_us;
    }
    int timeout_ms = wait_us == UINT64_MAX ? -1 : (int)((wait_us + 999u) / 1000u);
    struct pollfd pfd[2] = {{server.fd, POLLIN, 0}, {STDIN_FILENO, POLLIN, 0}};
    int r = poll(pfd, server.exit_on_stdin_eof ? 2u : 1u, timeout_ms);
    if (r < 0 && errno != EINTR) {
      perror("cf-sitl: poll");
      return 1;
    }
    if (r <= 0) {
      continue;
    }
    if (server.exit_on_stdin_eof && pfd[1].revents != 0 && !stdin_open()) {
      fprintf(stderr, "cf-sitl: stdin closed (--exit-on-stdin-eof): exiting\n");
      return 0;
    }
    if ((pfd[0].revents & POLLIN) == 0) {
      continue;
    }
    uint8_t buf[64];
    struct sockaddr_in from;
    socklen_t from_len = sizeof(from);
    ssize_t n = recvfrom(server.fd, buf, sizeof(buf), 0, (struct sockaddr *)&from, &from_len);
    if (n < 0) {
      continue;
    }
    wall = monotonic_us();
    if (!sitl.lockstep) {
      sitl_run_until(&sitl, wall + clock_offset);
    }
    handle_datagram(&server, buf, (size_t)n, &from, from_len, wall);
  }
}
