/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The CRTP link of the host app: Bitcraze's crtpLinkOperations on a UDP socket bound to
 * 127.0.0.1, one CRTP packet per datagram (header byte, then 0-30 payload bytes), which is what
 * cflib's udp:// driver sends and expects (cflib/crtp/udpdriver.py; cf-sitl speaks the same,
 * firmware/sitl/main.c). The peer is the sender of the latest packet; a null packet (header & 0xF3
 * = 0xF3, cflib's one-byte 0xFF scan probe) is answered with a null packet and not passed on,
 * as the Crazyflie's radio link consumes its null packets. Connected: a packet came within the
 * last second (radiolink.c's activity timeout). */
#ifndef HOST_LINK_H
#define HOST_LINK_H

#include <stdint.h>

#include "crtp.h"

/* Binds 127.0.0.1:port (0: a free one); the port bound, or -1 (errno set). */
int host_link_open(uint16_t port);
struct crtpLinkOperations *host_link_ops(void);

#endif
