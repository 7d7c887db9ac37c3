/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Per-anchor storage of the tag-side TDoA engine (docs/lps_tdoa3.md §4 steps 2, 3, 7, 8).
 *
 *  - 16 anchor slots. Looking up an id that has no slot creates one: the first unused slot, else
 *    the slot with the oldest last_update_ms strictly before now (slot 0 if none is older).
 *    Creating clears the slot. Slots are addressed by index, so a slot that is replaced while an
 *    engine step still refers to it behaves as on the tag, whose contexts hold a slot pointer.
 *  - Per slot, 16 remote RX entries (the anchor's RX stamp and 7-bit seq of a packet from a
 *    remote anchor), each valid for 30 ms, and 16 ToF entries, each valid for 2 s. Setting an
 *    entry reuses the entry with the same id, else the one with the earliest end of life.
 *    An entry is valid while its end of life is after now (times are uint32 ms, compared plainly).
 *  - The anchor position (from LPP) counts as fresh while (int32)stamp > (int32)(now - 2000). As
 *    on the tag, a slot's never-set position (stamp 0, (0,0,0)) is "fresh" in the first 2 s of
 *    uptime.
 */
#ifndef UWB_TDOA_STORAGE_H
#define UWB_TDOA_STORAGE_H

#include <stdbool.h>
#include <stdint.h>

#include "clock_correction.h"

#define UWB_ANCHOR_SLOTS 16u
#define UWB_REMOTE_ENTRIES 16u
#define UWB_TOF_ENTRIES 16u
#define UWB_REMOTE_VALID_MS 30u
#define UWB_TOF_VALID_MS 2000u
#define UWB_POSITION_VALID_MS 2000u

/* One entry of a slot's remote tables: the RX table (value = this anchor's 32-bit RX stamp of
 * Ar's packet, seq = that packet's 7-bit seq) or the ToF table (value = ToF this anchor <-> Ar in
 * this anchor's ticks incl. antenna delay, seq unused). */
typedef struct {
  uint8_t id;               /* remote anchor Ar */
  uint8_t seq;
  int64_t value;
  uint32_t end_of_life_ms;
} uwb_remote_entry_t;

typedef struct {
  bool used;
  uint8_t id;
  uint32_t last_update_ms;  /* when rx/tx/seq were last stored */
  int64_t rx_time;          /* tag's 40-bit RX stamp of the last packet */
  int64_t tx_time;          /* the anchor's 32-bit TX stamp of the last packet */
  uint8_t seq;              /* seq of the last packet (7 bits) */
  uwb_clock_correction_t cc;
  float position[3];
  uint32_t position_ms;
  uwb_remote_entry_t tof[UWB_TOF_ENTRIES];
  uwb_remote_entry_t remote[UWB_REMOTE_ENTRIES];
} uwb_anchor_slot_t;

typedef struct {
  uwb_anchor_slot_t slots[UWB_ANCHOR_SLOTS];
} uwb_tdoa_storage_t;

void uwb_storage_init(uwb_tdoa_storage_t *s);

/* Find the slot of `id` (true) or create one for it (false); *slot receives its index. */
bool uwb_storage_get_create(uwb_tdoa_storage_t *s, uint8_t id, uint32_t now_ms, uint8_t *slot);

void uwb_storage_set_remote_rx(uwb_anchor_slot_t *a, uint8_t remote_id, int64_t rx_time, uint8_t seq,
                               uint32_t now_ms);
/* The remote RX stamp, or 0 when there is no valid entry for remote_id. */
int64_t uwb_storage_remote_rx(const uwb_anchor_slot_t *a, uint8_t remote_id, uint32_t now_ms);

void uwb_storage_set_tof(uwb_anchor_slot_t *a, uint8_t remote_id, int64_t tof, uint32_t now_ms);
/* The ToF, or 0 when there is no valid entry for remote_id. */
int64_t uwb_storage_tof(const uwb_anchor_slot_t *a, uint8_t remote_id, uint32_t now_ms);

/* The valid remote entries in table order: ids[] and seqs[] (UWB_REMOTE_ENTRIES long); returns
 * their count. */
unsigned uwb_storage_remote_list(const uwb_anchor_slot_t *a, uint32_t now_ms, uint8_t ids[],
                                 uint8_t seqs[]);

void uwb_storage_set_position(uwb_anchor_slot_t *a, const float pos[3], uint32_t now_ms);
/* Copy the position to pos and return true if it is fresh (see above). */
bool uwb_storage_position(const uwb_anchor_slot_t *a, uint32_t now_ms, float pos[3]);

void uwb_storage_set_rx_tx(uwb_anchor_slot_t *a, int64_t rx_time, int64_t tx_time, uint8_t seq,
                           uint32_t now_ms);

#endif
