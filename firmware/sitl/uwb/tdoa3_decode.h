/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * TDoA3 frame decoder: a whole UWB frame as the DW1000 hands it to the tag (21-byte IEEE 802.15.4
 * MAC header + MAC payload, FCS already stripped), bounds-checked (docs/lps_tdoa3.md §1, §2.1).
 *
 * What is checked, and why:
 *  - The MAC header is not interpreted beyond its length and the source byte: real receivers never
 *    check FCF, seq, PAN or destination (no DW1000 frame filtering). anchor_id = frame byte 13
 *    (source address AND 0xFF), whatever the address base (0xBCCF anchors, 0xCFBC hybrid CFs).
 *  - The packet type is MAC payload byte 0 and must be 0x30. A thesis P2P frame (0xF1, docs/lps_tdoa3.md §6),
 *    a TDoA2 packet (0x22), an LPP (0xF0) or a TWR packet is not TDoA3 and gets UWB_TDOA3_ERR_TYPE.
 *  - A frame longer than the 802.15.4 limit (127 bytes with the 2-byte FCS, so 125 here) cannot
 *    have come off the air and gets UWB_TDOA3_ERR_FRAME_LEN. That limit also bounds the number of
 *    remote entries: (125 - 21 - 7) / 6 = 16 short entries, hence UWB_TDOA3_MAX_REMOTES = 16
 *    (real anchors send at most 8; the tag itself accepts any count that fits).
 *  - Remote entries are walked sequentially (6 bytes, or 8 with hasDistance = seq bit 7); a
 *    remoteCount that claims more entries than the frame holds gets UWB_TDOA3_ERR_REMOTES.
 *  - Bytes after the last entry are an LPP short packet when they start with 0xF0 and the type is
 *    0x01 (anchor position, 3 x float32 LE). As on the tag, other trailing bytes (no 0xF0 header,
 *    or another LPP type) are ignored and the packet decodes without a position, and bytes after
 *    the 12 position bytes are ignored (the tag does not check the LPP length). Where the tag would
 *    read past the received frame (0xF0 without a type byte, or an anchor-position LPP shorter than
 *    12 data bytes) the frame is malformed: UWB_TDOA3_ERR_LPP_TYPE / UWB_TDOA3_ERR_LPP_POSITION.
 *    A non-finite coordinate, or one beyond +-UWB_MAX_ANCHOR_COORD, is rejected with
 *    UWB_TDOA3_ERR_LPP_POSITION as well (deviation from the tag, which would feed it into its
 *    estimator: Bitcraze's kalman_core overflows on a coordinate of about 1e19 m or more, goes to
 *    NaN and halts on its own ASSERT(!isnan(HPHR)), found by fuzz_tdoa3; docs/design.md §3:
 *    malformed input is dropped).
 *
 * Fields are copied as the tag uses them: the header seq keeps all 8 on-air bits (the engine
 * masks it with 0x7F); a remote entry's seq byte is split into has_tof (bit 7) and seq (bits 0-6).
 */
#ifndef UWB_TDOA3_DECODE_H
#define UWB_TDOA3_DECODE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define UWB_MAC_HEADER_LEN 21u         /* FCF 2 + seq 1 + PAN 2 + dest 8 + src 8 */
#define UWB_MAC_SOURCE_OFFSET 13u      /* low byte of the source address = the sender id */
#define UWB_FRAME_MAX_LEN 125u         /* 127-byte 802.15.4 frame minus the 2-byte FCS */
#define UWB_PACKET_TYPE_TDOA3 0x30u
#define UWB_PACKET_TYPE_P2P 0xF1u      /* thesis fork P2P position frame (docs/lps_tdoa3.md §6.1) */
#define UWB_TDOA3_MAX_REMOTES 16u      /* 6-byte entries that fit in a UWB_FRAME_MAX_LEN frame */
#define UWB_MAX_ANCHOR_COORD 1.0e4f    /* m: no LPS system is 10 km wide */

typedef struct {
  uint8_t id;        /* remote anchor Ar */
  uint8_t seq;       /* on-air seq byte with bit 7 (hasDistance) cleared: seq of Ar's packet */
  uint32_t rx_time;  /* sender's 32-bit RX stamp of that packet, sender clock */
  uint16_t tof;      /* sender <-> Ar time of flight, sender ticks incl. antenna delay; 0 if !has_tof */
  bool has_tof;      /* bit 7 of the on-air seq byte: the entry is 8 bytes long */
} uwb_remote_t;

typedef struct {
  uint8_t anchor_id;     /* frame byte 13 */
  uint8_t seq;           /* header seq byte as on the air */
  uint32_t tx_time;      /* low 32 bits of the sender's TX stamp */
  uint8_t remote_count;  /* entries decoded (on UWB_TDOA3_ERR_REMOTES: index of the bad entry) */
  uwb_remote_t remotes[UWB_TDOA3_MAX_REMOTES];
  bool has_position;     /* an anchor-position LPP was appended */
  float position[3];     /* x, y, z in metres; 0 when !has_position */
} uwb_tdoa3_t;

/* Error codes: each names the field that failed (uwb_tdoa3_strerror gives the dotted name). */
typedef enum {
  UWB_TDOA3_OK = 0,
  UWB_TDOA3_ERR_ARG = -1,          /* NULL frame or output pointer */
  UWB_TDOA3_ERR_MAC_HEADER = -2,   /* "mac.header": shorter than the header + packet type byte */
  UWB_TDOA3_ERR_FRAME_LEN = -3,    /* "mac.length": longer than UWB_FRAME_MAX_LEN */
  UWB_TDOA3_ERR_TYPE = -4,         /* "tdoa3.type": payload[0] is not 0x30 (e.g. a P2P 0xF1) */
  UWB_TDOA3_ERR_HEADER = -5,       /* "tdoa3.header": fewer than 7 payload bytes */
  UWB_TDOA3_ERR_REMOTES = -6,      /* "tdoa3.remotes": remoteCount entries do not fit the frame */
  UWB_TDOA3_ERR_LPP_TYPE = -7,     /* "tdoa3.lpp.type": LPP header 0xF0 without a type byte */
  UWB_TDOA3_ERR_LPP_POSITION = -8, /* "tdoa3.lpp.position": short, non-finite or implausible position */
} uwb_tdoa3_err_t;

/* Decode frame[0..len). Returns UWB_TDOA3_OK or a negative uwb_tdoa3_err_t. Never reads outside
 * frame[0..len). *out is fully written on success; on error its content is partial and must not
 * be used, except remote_count as documented above. */
int uwb_tdoa3_decode(const uint8_t *frame, size_t len, uwb_tdoa3_t *out);

/* The dotted field name for an error code ("tdoa3.remotes", ...); "ok" for 0, "unknown" else. */
const char *uwb_tdoa3_strerror(int err);

#endif
