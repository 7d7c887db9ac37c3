/* SPDX-License-Identifier: GPL-3.0-or-later */
/* host_link.h. The socket is non-blocking: a FreeRTOS task of the POSIX port must not block in a
 * system call (it would stop every other task), so receivePacket, called in a loop by Bitcraze's
 * crtpRxTask, takes what has arrived and, when nothing has, sleeps one tick (1 ms). */
#include "host_link.h"

#include <errno.h>
#include <netinet/in.h>
#include <stdbool.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "FreeRTOS.h"
#include "task.h"

#define NULL_HEADER_MASK 0xF3u
#define ACTIVITY_TIMEOUT_MS 1000u

static int fd = -1;
static struct sockaddr_in peer;
static bool have_peer;
static TickType_t last_rx;

static int link_set_enable(bool enable)
{
  (void)enable;
  return 0;
}

static int link_send(CRTPPacket *pk)
{
  if (!have_peer || pk->size > CRTP_MAX_DATA_SIZE) {
    return false;
  }
  uint8_t buf[CRTP_MAX_DATA_SIZE + 1];
  buf[0] = pk->header;
  memcpy(&buf[1], pk->data, pk->size);
  ssize_t n;
  do {
    n = sendto(fd, buf, 1u + pk->size, 0, (const struct sockaddr *)&peer, sizeof(peer));
  } while (n < 0 && errno == EINTR);
  return n == (ssize_t)(1u + pk->size);
}

static int link_receive(CRTPPacket *pk)
{
  for (;;) {
    uint8_t buf[64];
    struct sockaddr_in from;
    socklen_t from_len = sizeof(from);
    ssize_t n = recvfrom(fd, buf, sizeof(buf), MSG_DONTWAIT, (struct sockaddr *)&from, &from_len);
    if (n < 0) {
      if (errno != EINTR) {
        vTaskDelay(1);
      }
      continue;
    }
    if (n < 1 || n > (ssize_t)(CRTP_MAX_DATA_SIZE + 1) || from_len != sizeof(from)) {
      continue;
    }
    if ((buf[0] & NULL_HEADER_MASK) == NULL_HEADER_MASK) {
      const uint8_t null_pk = NULL_HEADER_MASK;
      (void)sendto(fd, &null_pk, 1, 0, (const struct sockaddr *)&from, from_len);
      continue;
    }
    peer = from;
    have_peer = true;
    last_rx = xTaskGetTickCount();
    memset(pk, 0, sizeof(*pk));
    pk->header = buf[0];
    pk->size = (uint8_t)(n - 1);
    memcpy(pk->data, &buf[1], pk->size);
    return 0;
  }
}

static bool link_is_connected(void)
{
  return have_peer && xTaskGetTickCount() - last_rx < M2T(ACTIVITY_TIMEOUT_MS);
}

static int link_reset(void)
{
  return 0;
}

static struct crtpLinkOperations ops = {
    .setEnable = link_set_enable,
    .sendPacket = link_send,
    .receivePacket = link_receive,
    .isConnected = link_is_connected,
    .reset = link_reset,
};

int host_link_open(uint16_t port)
{
  fd = socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) {
    return -1;
  }
  struct sockaddr_in addr;
  memset(&addr, 0, sizeof(addr));
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(port);
  socklen_t len = sizeof(addr);
  if (bind(fd, (struct sockaddr *)&addr, sizeof(addr)) != 0 ||
      getsockname(fd, (struct sockaddr *)&addr, &len) != 0) {
    int saved = errno;
    close(fd);
    fd = -1;
    errno = saved;
    return -1;
  }
  return ntohs(addr.sin_port);
}

struct crtpLinkOperations *host_link_ops(void)
{
  return &ops;
}
