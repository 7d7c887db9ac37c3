/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * rtt_echo: the DUT side of the RTT link (firmware/link/rtt.c and firmware/link's reassembler and
 * encoder, the code the Crazyflie app runs) on the host, for tests/hil/test_rtt_link.py. Its RTT
 * control block and buffers live in a shared file mapping instead of the Crazyflie's RAM, so that
 * a stand-in for OpenOCD can read and write them as OpenOCD does over SWD.
 *
 *   rtt_echo <file> <up_size> <down_size>
 *
 * creates <file>, maps it shared, prints "rtt <address> <size>" (what OpenOCD's `rtt setup` is
 * given: the region to search for the id) and answers the bench as the app's link task does in
 * real time: HELLO with HELLO_ACK (caps UWB_RX, lockstep off, radio id 0x26), ADVANCE with
 * NOT_LOCKSTEP and an ACK, UWB_RX counted in ACK frames and frames_crc, every reassembly error as
 * ERROR. The counters at offset 0 of the mapping (rtt_echo_shared_t) tell the test what happened;
 * it ends the program by setting `stop`. Between polls of the down buffer it waits 100 us, as the
 * app's task waits on its receive queue.
 */
#define _GNU_SOURCE
#include <fcntl.h>
#include <inttypes.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <time.h>
#include <unistd.h>

#include "link_crc32.h"
#include "linkframe.h"
#include "rtt.h"

#define CB_OFFSET 64u  /* the block is not at the start: the stand-in has to search for it */
#define RADIO_ID 0x26u

/* At offset 0 of the mapping; tests/hil/test_rtt_link.py reads it with the same layout. */
typedef struct {
  volatile uint32_t handled;     /* packets taken from the down buffer and handled */
  volatile uint32_t up_dropped;  /* rtt_link_t.up_dropped */
  volatile uint32_t bad_len;     /* rtt_link_t.bad_len */
  volatile uint32_t stop;        /* set by the test */
} rtt_echo_shared_t;

typedef struct {
  link_rx_t rx;
  link_tx_t tx;
  rtt_link_t rtt;
  uint32_t frames, frames_crc;
} echo_t;

static uint64_t now_us(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

static void emit(void *ctx, const uint8_t *pkt, size_t len)
{
  echo_t *e = ctx;
  (void)rtt_link_send(&e->rtt, pkt, len);  /* a full buffer drops the packet and counts it */
}

static void handle(echo_t *e, const uint8_t *pkt, size_t len)
{
  link_rx_result_t res;
  link_rx_feed(&e->rx, pkt, len, &res);
  for (unsigned i = 0; i < res.nerr; i++) {
    link_tx_error(&e->tx, &res.err[i]);
  }
  if (!res.has_msg) {
    return;
  }
  const link_msg_t *m = &res.msg;
  if (m->kind == LINK_MSG_HELLO) {
    link_tx_restart(&e->tx);
    e->frames = 0;
    e->frames_crc = 0;
    link_tx_hello_ack(&e->tx, LINK_CAP_UWB_RX, 0u, RADIO_ID, now_us());
  } else if (m->kind == LINK_MSG_ADVANCE) {
    link_err_t err = {LINK_E_NOT_LOCKSTEP, m->type, e->rx.expected, m->seq};
    link_tx_error(&e->tx, &err);
    link_ack_t a = {.t_us = now_us(), .frames = e->frames, .frames_crc = e->frames_crc,
                    .errors = e->tx.errors};
    link_tx_ack(&e->tx, &a);
  } else if (m->kind == LINK_MSG_UWB) {
    e->frames++;
    e->frames_crc = link_crc32(e->frames_crc, m->data, m->len);
  }
}

static echo_t echo;

int main(int argc, char **argv)
{
  if (argc != 4) {
    fprintf(stderr, "usage: rtt_echo <file> <up_size> <down_size>\n");
    return 2;
  }
  unsigned up_size = (unsigned)strtoul(argv[2], NULL, 10);
  unsigned down_size = (unsigned)strtoul(argv[3], NULL, 10);
  if (up_size < LINK_MTU + 2u || down_size < LINK_MTU + 2u) {
    fprintf(stderr, "rtt_echo: buffers need at least %u bytes\n", LINK_MTU + 2u);
    return 2;
  }
  size_t size = CB_OFFSET + sizeof(rtt_cb_t) + up_size + down_size;
  (void)prctl(PR_SET_PDEATHSIG, SIGTERM);  /* never outlive the test */
  int fd = open(argv[1], O_RDWR | O_CREAT | O_TRUNC, 0600);
  if (fd < 0 || ftruncate(fd, (off_t)size) != 0) {
    perror(argv[1]);
    return 1;
  }
  uint8_t *mem = mmap(NULL, size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  if (mem == MAP_FAILED) {
    perror("mmap");
    return 1;
  }
  rtt_echo_shared_t *sh = (rtt_echo_shared_t *)mem;
  rtt_cb_t *cb = (rtt_cb_t *)(mem + CB_OFFSET);
  uint8_t *up = mem + CB_OFFSET + sizeof(rtt_cb_t);
  link_rx_init(&echo.rx);
  link_tx_init(&echo.tx, emit, &echo);
  rtt_link_init(&echo.rtt, cb, up, up_size, up + up_size, down_size);
  printf("rtt 0x%" PRIxPTR " %zu\n", (uintptr_t)mem, size);
  fflush(stdout);

  const struct timespec poll = {0, 100000};
  while (!sh->stop) {
    uint8_t pkt[LINK_MTU];
    size_t n = rtt_link_take(&echo.rtt, pkt);
    sh->bad_len = echo.rtt.bad_len;  /* published before any answer to the packet after them */
    atomic_thread_fence(memory_order_release);
    if (n != 0) {
      handle(&echo, pkt, n);
    }
    sh->up_dropped = echo.rtt.up_dropped;
    atomic_thread_fence(memory_order_release);
    if (n == 0) {
      nanosleep(&poll, NULL);
      continue;
    }
    sh->handled = sh->handled + 1u;
  }
  return 0;
}
