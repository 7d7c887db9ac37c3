/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The thesis fork's P2P position frame (docs/lps_tdoa3.md §6.1), byte-exact:
 *
 *   offset  bytes  content
 *   0..12   13     zero: FCF, seq, PAN and destination are never initialised by the fork
 *   13..20  8      source address: id CF 00 00 00 00 00 00 (0xCFBC base with the low byte = id)
 *   21      1      0xF1 (payload[0], SHORT_P2P)
 *   22      1      0xF1 (payload[1], never checked by receivers)
 *   23..34  12     x, y, z as float32 little-endian (the sender's stateEstimate, m)
 *
 * 35 bytes in all (the radio appends a 2-byte FCS). Like the fork, the decoder takes the sender id
 * from frame byte 13 and does not check the other header bytes or payload[1]; unlike the fork, it
 * requires exactly 35 bytes and finite coordinates within FC_MAX_COORD. */
#ifndef FC_P2P_H
#define FC_P2P_H

#include "fc_types.h"

#define FC_P2P_FRAME_LEN 35u
#define FC_P2P_TYPE 0xF1u
#define FC_P2P_SRC_OFFSET 13u   /* frame byte holding the sender id */
#define FC_P2P_TYPE_OFFSET 21u  /* MAC header length: payload[0] */
#define FC_P2P_POS_OFFSET 23u   /* payload[2]: the three floats */

/* Every outcome of handling one frame; fc_core counts each of them. */
typedef enum {
  FC_P2P_STORED = 0,          /* accepted: latest position and rx time of that neighbour updated */
  FC_P2P_ERR_LENGTH,          /* malformed: not exactly 35 bytes (truncated or oversized), or NULL */
  FC_P2P_ERR_TYPE,            /* malformed: payload[0] is not 0xF1 */
  FC_P2P_ERR_POSITION,        /* malformed: a coordinate is NaN, infinite or beyond FC_MAX_COORD */
  FC_P2P_IGNORED_NO_TABLE,    /* well formed, but no formation table is active */
  FC_P2P_IGNORED_UNKNOWN_ID,  /* well formed, sender id not in the formation table */
  FC_P2P_IGNORED_OWN_ID,      /* well formed, sender id equals the DUT's own id */
  FC_P2P_IGNORED_MISSING,     /* well formed, sender is the agent declared missing (fc.missingDrone) */
  FC_P2P_STATUS_COUNT
} fc_p2p_status_t;

/* Decodes a frame. On success (FC_P2P_STORED) *id and *pos are set; otherwise they are left
 * untouched and the return value (one of the FC_P2P_ERR_*) names the defect. */
fc_p2p_status_t fc_p2p_decode(const uint8_t *frame, size_t len, uint8_t *id, fc_vec3_t *pos);

/* Encodes the frame for sender `own_id` at `pos`. Returns 35, or 0 (nothing written) when buf is
 * NULL or cap < 35. */
size_t fc_p2p_encode(uint8_t own_id, fc_vec3_t pos, uint8_t *buf, size_t cap);

const char *fc_p2p_status_name(fc_p2p_status_t s);

#endif /* FC_P2P_H */
