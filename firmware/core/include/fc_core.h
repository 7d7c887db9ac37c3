/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Portable formation-control core: affine formation control (AFC), relative affine localisation
 * (RAL), the thesis P2P frame, the run-time formation table and the statistics budgets need.
 *
 * Rules: C11, no OS, no Crazyflie headers, no malloc, no globals. All state lives in one fc_core_t
 * owned by the caller (static storage; sizeof(fc_core_t) is printed by the Cortex-M4F build).
 * Time is always an argument: now_us is the DUT's clock in microseconds (monotonic). The core is
 * not reentrant: a port calls it from one task, or serialises the calls.
 *
 * Typical port (SITL or Crazyflie app), per UWB radio event at time t:
 *     fc_on_uwb_event(c, t);                     first thing (hybrid mode runs the law here)
 *     payload[0] == 0x30: fc_count_tdoa3_rx(c); ...TDoA engine...
 *     payload[0] == 0xF1: fc_handle_p2p(c, frame, len, t);   (p2p mode runs the law here)
 *     n = fc_p2p_tx(c, t, buf, sizeof buf); if (n) transmit buf
 * and whenever the state estimate changes: fc_set_own_estimate(c, pos, t); the commander reads
 * fc_get_setpoint(). Params may be written directly in c->params (their types match the CRTP
 * param types) or through fc_set_params(), which validates. */
#ifndef FC_CORE_H
#define FC_CORE_H

#include "fc_afc.h"
#include "fc_p2p.h"
#include "fc_ral.h"
#include "fc_stats.h"
#include "fc_table.h"
#include "fc_types.h"

typedef enum { FC_MODE_P2P = 0, FC_MODE_HYBRID = 1 } fc_mode_t;
typedef enum { FC_POS_UWB = 0, FC_POS_IDEAL = 1 } fc_pos_source_t;

/* Thesis-compatible params (docs/design.md §1). Defaults set by fc_init are in brackets. */
typedef struct {
  uint8_t formation_control;   /* fc.formationControl: 0 off [0], anything else on */
  uint8_t missing_index;       /* fc.missingDrone: table INDEX 0..n-1 of a drone whose frames are
                                  ignored and whose position is inferred; FC_NO_MISSING (or any
                                  index >= n, or the DUT's own index) = none [255] */
  uint8_t mode;                /* fc.mode: fc_mode_t [FC_MODE_P2P]; any other value: the law never
                                  runs (fc_set_params refuses such values) */
  uint8_t pos_source;          /* fc.posSource: fc_pos_source_t [FC_POS_UWB]. The core does not read
                                  it: the port decides what it passes to fc_set_own_estimate */
  uint16_t p2p_tx_rate_hz;     /* fc.p2pTxRate: 0 = a frame on every fc_p2p_tx call (the thesis's
                                  unthrottled TX on every UWB event) [0] */
  uint32_t missing_timeout_ms; /* fc.missingTimeout: a neighbour silent for MORE than this is
                                  missing; 0 = off [0] */
} fc_params_t;

typedef enum {
  FC_PARAMS_OK = 0,
  FC_PARAMS_ERR_MODE,       /* mode not FC_MODE_P2P / FC_MODE_HYBRID */
  FC_PARAMS_ERR_POS_SOURCE, /* pos_source not FC_POS_UWB / FC_POS_IDEAL */
} fc_params_status_t;

typedef enum { FC_SETPOINT_POSITION = 1, FC_SETPOINT_VELOCITY = 2 } fc_setpoint_kind_t;

typedef enum {
  FC_SP_LEADER = 0,     /* leader: absolute position target */
  FC_SP_FULL,           /* follower: every neighbour's latest P2P position was used */
  FC_SP_RAL,            /* follower: the neighbours in `inferred` were inferred by RAL */
  FC_SP_RAL_DEGENERATE, /* as FC_SP_RAL with exactly d known neighbours: the fit is exact, so the
                           command is identically zero whatever the positions (docs/afc_ral.md §6) */
  FC_SP_HOLD,           /* follower: RAL refused (ral_status says why); zero velocity, i.e. hold,
                           never a law fed with stale or zero positions */
} fc_setpoint_status_t;

typedef struct {
  uint8_t kind;        /* fc_setpoint_kind_t */
  uint8_t status;      /* fc_setpoint_status_t */
  uint8_t ral_status;  /* fc_ral_status_t of this execution; FC_RAL_OK when RAL was not needed */
  bool z_hold;         /* VELOCITY of a 2-D formation: z is held absolute at position.z */
  uint16_t inferred;   /* bit j: neighbour index j was not known (missing by param, silent beyond
                          the timeout, or never heard) and was inferred (FC_SP_RAL*) or not
                          available (FC_SP_HOLD) */
  fc_vec3_t position;  /* POSITION: the target (x, y, z). VELOCITY: (0, 0, altitude) when z_hold,
                          else (0, 0, 0) */
  fc_vec3_t velocity;  /* VELOCITY: WORLD-frame m/s (vz = 0 when z_hold). POSITION: (0, 0, 0) */
  uint32_t seq;        /* 1 for the first setpoint, +1 per setpoint */
  uint64_t issued_us;  /* DUT time of the law execution that issued it */
  uint64_t estimate_us; /* DUT time of the own estimate it was computed from */
} fc_setpoint_t;

/* Latest P2P knowledge of one agent, by table index. */
typedef struct {
  float pos[FC_MAX_DIM];
  uint64_t rx_us;
  bool heard;   /* a position is stored (cleared while the agent is declared missing) */
  bool pending; /* stored since the last setpoint: its latency is not recorded yet */
} fc_neighbour_t;

/* Cycle (or microsecond) counter used to time the law; ticks wrap modulo 2^32. */
typedef uint32_t (*fc_cycle_fn_t)(void *ctx);

typedef struct {
  fc_cycle_fn_t fn; /* NULL: execution times are not measured */
  void *ctx;
  float ticks_per_us;
} fc_exec_clock_t;

typedef struct {
  fc_rate_t control_rate;  /* fc.controlRate: law executions per second */
  fc_rate_t p2p_rate;      /* fc.P2PRate: frames handed to fc_handle_p2p per second */
  fc_rate_t rx_rate;       /* fc.rxRate: TDoA3 packets per second (fc_count_tdoa3_rx) */
  fc_latency_t latency;    /* us of DUT time from a stored P2P frame of one of the DUT's
                              neighbours (non-zero weight) to the first follower setpoint issued
                              at or after it: one sample per such frame (frames replaced before a
                              setpoint are counted in p2p_superseded instead) */
  fc_exec_stat_t afc_exec; /* one law execution, RAL included */
  fc_exec_stat_t ral_exec; /* the RAL fit and inference alone */
  uint32_t law_executions; /* law invoked with formation control on, as the fork's
                              formationControlLoop calls (what controlRate counts); the skipped
                              ones are also counted below, the others issue a setpoint */
  uint32_t law_skipped_no_table;    /* ...but no formation table was active */
  uint32_t law_skipped_no_estimate; /* ...but no own estimate was ever accepted */
  uint32_t own_rejected;            /* fc_set_own_estimate calls refused (NaN, beyond FC_MAX_COORD) */
  uint32_t setpoints;               /* setpoints issued */
  uint32_t p2p[FC_P2P_STATUS_COUNT]; /* frames by outcome (index = fc_p2p_status_t) */
  uint32_t p2p_malformed;           /* frames with an FC_P2P_ERR_* outcome */
  uint32_t p2p_superseded;          /* stored frames replaced before any setpoint used them */
  uint32_t p2p_tx;                  /* frames produced by fc_p2p_tx */
  uint32_t tables_accepted;
  uint32_t tables_rejected;
  uint8_t last_table_status;        /* fc_table_status_t of the latest upload */
  uint32_t ral[FC_RAL_STATUS_COUNT]; /* RAL fits by outcome: [FC_RAL_OK] = fits done, the other
                                        entries = refusals by reason */
  uint32_t ral_refusals;            /* sum of the refusal entries */
  uint32_t ral_degenerate;          /* fits with exactly d known neighbours (zero command) */
} fc_stats_t;

typedef struct {
  uint8_t own_id;
  fc_params_t params;
  bool table_valid;
  fc_table_t table;   /* the active table */
  fc_table_t staging; /* upload target; becomes active only when valid */
  fc_table_work_t table_work;
  fc_neighbour_t nb[FC_MAX_AGENTS];         /* by index of the active table */
  fc_neighbour_t nb_staging[FC_MAX_AGENTS]; /* upload: knowledge carried over by radio id */
  float own_pos[FC_MAX_DIM]; /* x, y, z of the latest accepted own estimate */
  bool own_valid;
  uint64_t own_us;
  bool have_setpoint;
  fc_setpoint_t setpoint;
  uint64_t next_tx_us;
  fc_ral_t ral;
  float ral_pos[FC_MAX_AGENTS][FC_MAX_DIM]; /* inferred positions of the latest setpoint: valid
                                               for its `inferred` bits when status is FC_SP_RAL* */
  fc_exec_clock_t clock;
  fc_stats_t stats;
} fc_core_t;

typedef struct {
  float control_rate;
  float p2p_rate;
  float rx_rate;
} fc_rates_t;

/* Resets everything: no table, default params, zero statistics. */
void fc_init(fc_core_t *c, uint8_t own_radio_id);

/* Validates and applies all params at once; on error nothing changes. */
fc_params_status_t fc_set_params(fc_core_t *c, const fc_params_t *p);

/* Times the law with the caller's counter (NULL fn disables timing). */
void fc_set_exec_clock(fc_core_t *c, fc_cycle_fn_t fn, void *ctx, float ticks_per_us);

/* Uploads a formation table blob (FORMATION_TABLE.md). FC_TABLE_OK: the table is active; the
 * P2P knowledge of agents present in both tables (same radio id) is kept. Any other status: the
 * blob is rejected whole, counted, and the previous table (if any) stays active unchanged. */
fc_table_status_t fc_table_upload(fc_core_t *c, const uint8_t *blob, size_t len);

/* The active table, or NULL. */
const fc_table_t *fc_active_table(const fc_core_t *c);

/* Handles one received P2P frame (payload[0] == 0xF1) at DUT time now_us. Malformed frames are
 * counted and dropped; unknown ids, the DUT's own id and the agent declared missing are counted
 * and ignored; otherwise the sender's latest position and rx time are stored. In p2p mode the law
 * then runs (thesis Algorithm 3), only after a STORED frame, i.e. when there is new information. */
fc_p2p_status_t fc_handle_p2p(fc_core_t *c, const uint8_t *frame, size_t len, uint64_t now_us);

/* Start of every UWB radio event (rx, tx done, timeout). In hybrid mode the law runs here, before
 * the event's packet is handled (thesis Algorithm 2). */
void fc_on_uwb_event(fc_core_t *c, uint64_t now_us);

/* One TDoA3 packet (payload[0] == 0x30) was received: counted by fc.rxRate. */
void fc_count_tdoa3_rx(fc_core_t *c);

/* The DUT's own state estimate (world frame). false (counted, previous estimate kept) when a
 * coordinate is NaN, infinite or beyond FC_MAX_COORD. */
bool fc_set_own_estimate(fc_core_t *c, fc_vec3_t pos, uint64_t now_us);

/* The latest setpoint. false (and *out untouched) while formation control is off or before the
 * first setpoint. */
bool fc_get_setpoint(const fc_core_t *c, fc_setpoint_t *out);

/* The DUT's own P2P frame if one is due at now_us: at p2p_tx_rate_hz (period 1e6/rate us, without
 * drift; after a gap it restarts from now), or on every call when the rate is 0. Needs an own
 * estimate; sent whether formation control is on or not (as the fork). Returns the frame length
 * (35) or 0. */
size_t fc_p2p_tx(fc_core_t *c, uint64_t now_us, uint8_t *buf, size_t cap);

/* Reads the three fc.* rates (statsCnt semantics, so this updates their caches). */
void fc_read_rates(fc_core_t *c, uint64_t now_us, fc_rates_t *out);

#endif /* FC_CORE_H */
