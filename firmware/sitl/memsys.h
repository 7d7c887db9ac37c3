/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The memory port (CRTP 4) of cf-sitl, answering with what exists: one memory, the high-level
 * commander's trajectory memory (cflib type 0x12, TYPE_TRAJ, 4096 bytes as the firmware's), which
 * cflib's TrajectoryMemory writes and start_trajectory reads (commander.h). No deck, 1-wire or
 * EEPROM memories: there is no hardware behind cf-sitl.
 *
 *   channel 0 info:  [1] -> [1, count];  [2, id] -> [2, id, type, size u32, address 8 bytes (0)],
 *                    or [2, id] for an unknown id (cflib's "no info" case)
 *   channel 1 read:  [id, addr u32, n u8] -> [id, addr u32, status, n bytes]   (n <= 24)
 *   channel 2 write: [id, addr u32, bytes...] -> [id, addr u32, status]
 * Status 0 ok, else EIO (5): unknown id, or a range outside the memory.
 */
#ifndef SITL_MEMSYS_H
#define SITL_MEMSYS_H

#include <stdbool.h>
#include <stdint.h>

#include "crtp.h"

#define SITL_MEM_TRAJ_SIZE 4096u
#define SITL_MEM_TYPE_TRAJ 0x12u

typedef struct {
  uint8_t traj[SITL_MEM_TRAJ_SIZE];
  uint32_t writes, reads, refused;
} sitl_mem_t;

void sitl_mem_init(sitl_mem_t *m);
/* Handles a port-4 packet; false if it is none of the above (no reply sent). */
bool sitl_mem_handle(sitl_mem_t *m, const crtp_packet_t *rx, const crtp_sink_t *out);

#endif
