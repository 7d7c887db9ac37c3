/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * HIL link frames, DUT side (firmware/LINK_FRAMES.md is the specification; section numbers
 * below refer to it). Portable C: no OS, no allocation, all state in the structs.
 *
 *  - link_rx_t: receives bench-to-DUT app-channel packets, checks sequence numbers (§1),
 *    reassembles fragmented messages (§3) and decodes them; every loss, reorder, orphan or
 *    malformed packet yields an error record (the caller reports it upstream), never a
 *    mis-assembled message.
 *  - link_tx_t: encodes and fragments DUT-to-bench frames (§5) and numbers them.
 */
#ifndef LINKFRAME_H
#define LINKFRAME_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define LINK_VERSION 2u
#define LINK_MTU 30u
#define LINK_TABLE_MAX 4096u
#define LINK_FRAME_MAX 125u
#define LINK_MAC_HEADER_LEN 21u
#define LINK_CONT_DATA 28u
#define LINK_VERSION_COMPACT 3u  /* version 2 + UWB_RX_DELTA (§3.2), announced by LINK_CAP_COMPACT */
#define LINK_REF_SLOTS 8u        /* references kept: anchor id's slot is id % LINK_REF_SLOTS */
#define LINK_DELTA_ENTRIES_MAX 15u
#define LINK_PLANT_BODY 38u      /* PLANT_STATE body bytes (§4) */
/* PLANT_STATE fixed-point units (§4): the decoded value is the integer times the unit. */
#define LINK_PLANT_POS_UNIT 1e-3f            /* m (i24) */
#define LINK_PLANT_VEL_UNIT 1e-3f            /* m/s (i16) */
#define LINK_PLANT_ACC_UNIT 2e-3f            /* m/s^2 (i16) */
#define LINK_PLANT_Q_UNIT (1.0f / 32767.0f)  /* quaternion component (i16) */
#define LINK_PLANT_OMEGA_UNIT 1e-3f          /* rad/s (i16) */

enum {
  LINK_T_HELLO = 0x01,
  LINK_T_ADVANCE = 0x02,
  LINK_T_IDEAL_POS = 0x03,
  LINK_T_PLANT_STATE = 0x04,
  LINK_T_UWB_RX = 0x10,  /* + form */
  LINK_T_UWB_RX_DELTA = 0x14,
  LINK_T_TABLE = 0x20,
  LINK_T_CONT = 0x7F,
  LINK_T_HELLO_ACK = 0x81,
  LINK_T_ACK = 0x82,
  LINK_T_TABLE_RESULT = 0x83,
  LINK_T_ERROR = 0x84,
  LINK_T_SETPOINT = 0x85,
  LINK_T_UWB_TX = 0x90,  /* + form */
};

enum { LINK_FORM_RAW = 0, LINK_FORM_ANCHOR = 1, LINK_FORM_P2P = 2, LINK_FORM_TDOA3 = 3 };

enum {
  LINK_E_SEQ_GAP = 1,
  LINK_E_SEQ_STALE = 2,
  LINK_E_ORPHAN_CONT = 3,
  LINK_E_INTERRUPTED = 4,
  LINK_E_MALFORMED = 5,
  LINK_E_UNKNOWN_TYPE = 6,
  LINK_E_QUEUE_FULL = 7,
  LINK_E_TIME_BACKWARDS = 8,
  LINK_E_NOT_LOCKSTEP = 9,
  LINK_E_VERSION = 10,
  LINK_E_TOO_FAR = 11,
  LINK_E_NO_REF = 12,
};

#define LINK_MAX_ADVANCE_US 600000000ull  /* 600 s: the largest step of one ADVANCE */

enum {
  LINK_CAP_LOCKSTEP = 1u << 0,
  LINK_CAP_UWB_RX = 1u << 1,
  LINK_CAP_TABLE = 1u << 2,
  LINK_CAP_IDEAL_POS = 1u << 3,
  LINK_CAP_TX_MIRROR = 1u << 4,
  LINK_CAP_SETPOINT = 1u << 5,
  LINK_CAP_COMPACT = 1u << 6,
  LINK_CAP_PLANT_STATE = 1u << 7,
};

#define LINK_HELLO_FLAG_LOCKSTEP 0x01u

enum { LINK_SP_POSITION = 1, LINK_SP_VELOCITY = 2 };

/* --- header elision (§3.1) --- */

/* The form an encoder uses for frame[0..len): ANCHOR or P2P when the MAC header matches that
 * template byte for byte, else RAW. */
uint8_t link_frame_form(const uint8_t *frame, size_t len);
/* Rebuilds the frame of a message body into out (LINK_FRAME_MAX bytes); returns its length, or
 * 0 if body_len is outside the form's range (§3.1). */
size_t link_frame_rebuild(uint8_t form, const uint8_t *body, size_t body_len, uint8_t *out);

/* --- receiving (bench to DUT) --- */

typedef enum {
  LINK_MSG_HELLO = 1,
  LINK_MSG_ADVANCE,
  LINK_MSG_IDEAL_POS,
  LINK_MSG_UWB,
  LINK_MSG_TABLE,
  LINK_MSG_PLANT_STATE,
} link_msg_kind_t;

typedef struct {
  link_msg_kind_t kind;
  uint8_t type, seq;           /* type of the message's first packet, seq of its last packet */
  uint8_t version, flags;      /* HELLO */
  uint16_t caps;               /* HELLO */
  uint64_t t_us;               /* ADVANCE */
  uint32_t dt_us;              /* UWB, IDEAL_POS, PLANT_STATE: time after the window base */
  uint64_t rx_ticks;           /* UWB: 40-bit DW1000 RX stamp */
  float pos[3], vel[3];        /* IDEAL_POS, PLANT_STATE (m, m/s, world) */
  float acc[3];                /* PLANT_STATE: world acceleration without gravity, m/s^2 */
  float q[4];                  /* PLANT_STATE: body-to-world quaternion w x y z (as sent) */
  float omega[3];              /* PLANT_STATE: body angular rate, rad/s */
  const uint8_t *data;         /* UWB: the rebuilt frame; TABLE: the blob (valid until the next feed) */
  size_t len;
} link_msg_t;

typedef struct {
  uint8_t code, rx_type, expected, rx_seq;
} link_err_t;

typedef struct {
  link_err_t err[2];
  uint8_t nerr;
  bool has_msg;
  link_msg_t msg;
} link_rx_result_t;

/* The latest TDoA3 anchor frame rebuilt in a slot (§3.2): what a UWB_RX_DELTA is coded against. */
typedef struct {
  bool valid;
  uint8_t len;
  uint64_t rx_ticks;
  uint8_t frame[LINK_FRAME_MAX];
} link_ref_t;

typedef struct {
  bool have_expected;
  uint8_t expected;
  uint8_t type;            /* start type of the message in progress, 0 = none */
  uint16_t total, got;     /* body bytes expected / received */
  uint64_t rx_ticks;
  uint32_t dt_us;
  uint8_t body[LINK_TABLE_MAX];
  uint8_t frame[LINK_FRAME_MAX];
  link_ref_t refs[LINK_REF_SLOTS];  /* cleared by HELLO and by every error but NO_REF */
} link_rx_t;

void link_rx_init(link_rx_t *rx);
/* Feeds one app-channel payload; res gets up to two errors and at most one complete message. */
void link_rx_feed(link_rx_t *rx, const uint8_t *pkt, size_t len, link_rx_result_t *res);

/* --- sending (DUT to bench) --- */

typedef void (*link_emit_fn)(void *ctx, const uint8_t *pkt, size_t len);

typedef struct {
  uint8_t seq;        /* of the next packet */
  uint16_t errors;    /* ERROR frames sent */
  link_emit_fn emit;
  void *ctx;
} link_tx_t;

typedef struct {
  uint64_t t_us;
  uint32_t frames, frames_crc;
  uint16_t errors, queued;
  uint32_t tx_count, sp_seq;
} link_ack_t;

#define LINK_SP_FLAG_Z_HOLD 0x01u

typedef struct {
  uint32_t sp_seq;
  uint64_t t_us;
  uint8_t kind;       /* LINK_SP_POSITION or LINK_SP_VELOCITY */
  uint8_t status;     /* the core's fc_setpoint_status_t */
  uint8_t flags;      /* LINK_SP_FLAG_Z_HOLD */
  float v[3];         /* POSITION: target x, y, z; VELOCITY: world-frame vx, vy, vz */
  float z_hold;       /* altitude held (m) when LINK_SP_FLAG_Z_HOLD, else 0 */
} link_setpoint_t;

void link_tx_init(link_tx_t *tx, link_emit_fn emit, void *ctx);
/* Restarts the upstream numbering at 0 (done before HELLO_ACK). */
void link_tx_restart(link_tx_t *tx);
void link_tx_hello_ack(link_tx_t *tx, uint16_t caps, uint8_t flags, uint8_t radio_id, uint64_t now_us);
void link_tx_ack(link_tx_t *tx, const link_ack_t *ack);
void link_tx_table_result(link_tx_t *tx, int8_t status, uint16_t total_len);
/* Sends ERROR for e, counting it. */
void link_tx_error(link_tx_t *tx, const link_err_t *e);
void link_tx_setpoint(link_tx_t *tx, const link_setpoint_t *sp);
/* Sends a UWB frame the DUT transmitted (len 22..125), fragmented, with its TX stamp and time. */
void link_tx_uwb(link_tx_t *tx, const uint8_t *frame, size_t len, uint64_t tx_ticks, uint64_t t_us);

#endif
