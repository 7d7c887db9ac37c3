/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "memsys.h"

#include <string.h>

#include "link_le.h"

enum { CH_INFO = 0, CH_READ = 1, CH_WRITE = 2 };
enum { INFO_NBR = 1, INFO_DETAILS = 2 };
enum { MEM_TRAJ_ID = 0, MEM_COUNT = 1, MEM_EIO = 5, MEM_MAX_READ = 24 };

void sitl_mem_init(sitl_mem_t *m)
{
  memset(m, 0, sizeof(*m));
}

static bool in_range(uint32_t addr, uint32_t n)
{
  return addr <= SITL_MEM_TRAJ_SIZE && n <= SITL_MEM_TRAJ_SIZE - addr;
}

static bool handle_info(const crtp_packet_t *rx, crtp_packet_t *pk)
{
  if (rx->size >= 1 && rx->data[0] == INFO_NBR) {
    pk->data[0] = INFO_NBR;
    pk->data[1] = MEM_COUNT;
    pk->size = 2;
    return true;
  }
  if (rx->size >= 2 && rx->data[0] == INFO_DETAILS) {
    pk->data[0] = INFO_DETAILS;
    pk->data[1] = rx->data[1];
    pk->size = 2;
    if (rx->data[1] == MEM_TRAJ_ID) {
      pk->data[2] = SITL_MEM_TYPE_TRAJ;
      link_le_put(&pk->data[3], SITL_MEM_TRAJ_SIZE, 4);
      memset(&pk->data[7], 0, 8);
      pk->size = 15;
    }
    return true;
  }
  return false;
}

bool sitl_mem_handle(sitl_mem_t *m, const crtp_packet_t *rx, const crtp_sink_t *out)
{
  crtp_packet_t pk;
  crtp_init(&pk, CRTP_PORT_MEM, rx->channel);
  bool ok;
  if (rx->channel == CH_INFO) {
    ok = handle_info(rx, &pk);
  } else if (rx->channel == CH_READ && rx->size >= 6) {
    uint32_t addr = (uint32_t)link_le_get(&rx->data[1], 4);
    uint8_t n = rx->data[5];
    memcpy(pk.data, rx->data, 5);
    bool good = rx->data[0] == MEM_TRAJ_ID && n <= MEM_MAX_READ && in_range(addr, n);
    pk.data[5] = good ? 0u : (uint8_t)MEM_EIO;
    pk.size = 6;
    if (good) {
      memcpy(&pk.data[6], &m->traj[addr], n);
      pk.size = (uint8_t)(6u + n);
      m->reads++;
    }
    ok = true;
  } else if (rx->channel == CH_WRITE && rx->size >= 5) {
    uint32_t addr = (uint32_t)link_le_get(&rx->data[1], 4);
    uint32_t n = rx->size - 5u;
    bool good = rx->data[0] == MEM_TRAJ_ID && in_range(addr, n);
    if (good) {
      memcpy(&m->traj[addr], &rx->data[5], n);
      m->writes++;
    }
    memcpy(pk.data, rx->data, 5);
    pk.data[5] = good ? 0u : (uint8_t)MEM_EIO;
    pk.size = 6;
    ok = true;
  } else {
    ok = false;
  }
  if (ok) {
    crtp_send(out, &pk);
  } else {
    m->refused++;
  }
  return ok;
}
