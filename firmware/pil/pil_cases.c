/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "pil_cases.h"

#include <math.h>
#include <string.h>

#include "pil_inputs.h"

/* DUT uptime of every timed call; stored P2P frames are 1 ms older. */
#define NOW_US 10000000u
#define P2P_AGE_US 1000u

/* The cage map of fixtures/formations/five.toml and seven.toml: A = diag(0.67, 1), b = (-0.34, 0)
 * takes the nominal shapes to the leaders' set-points. */
static const double map2_a[4] = {0.67, 0.0, 0.0, 1.0};
static const double map2_b[2] = {-0.34, 0.0};
/* A generic 3-D affine image (scale, shear, translation) for the 3-D formation. */
static const double map3_a[9] = {0.8, 0.1, 0.0, 0.0, 1.1, 0.05, 0.0, 0.0, 0.9};
static const double map3_b[3] = {0.2, -0.1, 1.0};
/* The DUT's estimate is this far from its target in the AFC cases, so the law has work to do. */
static const float own_error[2] = {0.12f, -0.08f};

#define TOL_POS 1e-4f /* m: float32 RAL on metre-scale inputs */
#define TOL_VEL 1e-4f /* m/s */

static void place(pil_bench_t *b, const double *a, const double *off) {
  const fc_test_formation_t *f = &b->formation;
  memset(b->nominal, 0, sizeof b->nominal);
  memset(b->truth, 0, sizeof b->truth);
  for (size_t i = 0; i < f->n; i++) {
    for (size_t r = 0; r < f->d; r++) {
      double v = off[r];
      for (size_t k = 0; k < f->d; k++) {
        v += a[r * f->d + k] * f->nominal[i][k];
      }
      b->nominal[i][r] = (float)f->nominal[i][r];
      b->truth[i][r] = (float)v;
    }
    if (f->d == 2u) {
      b->truth[i][2] = (float)f->altitude;
    }
  }
}

static void use_five(pil_bench_t *b) {
  fc_test_five(&b->formation);
  place(b, map2_a, map2_b);
}

static void use_seven(pil_bench_t *b) {
  b->formation = pil_seven;
  place(b, map2_a, map2_b);
}

static void use_seven_3d(pil_bench_t *b) {
  fc_test_seven_3d(&b->formation);
  fc_test_affine_targets(&b->formation, map3_a, map3_b);
  place(b, map3_a, map3_b);
}

static bool is_neighbour(const pil_bench_t *b, uint8_t j) {
  return j != b->own && b->formation.weight[b->own][j] != 0.0;
}

/* A fresh core for DUT index `own`: table uploaded, formation control on, own estimate set. */
static const char *start_core(pil_bench_t *b, uint8_t own, uint8_t mode, uint8_t missing, bool displaced) {
  b->own = own;
  b->missing = missing;
  if (fc_test_core(&b->core, b->formation.id[own], &b->formation, mode) != FC_TABLE_OK) {
    return "formation table rejected";
  }
  b->core.params.missing_index = missing;
  const float *t = b->truth[own];
  b->own_estimate.x = t[0] + (displaced ? own_error[0] : 0.0f);
  b->own_estimate.y = t[1] + (displaced ? own_error[1] : 0.0f);
  b->own_estimate.z = t[2];
  return fc_set_own_estimate(&b->core, b->own_estimate, NOW_US - P2P_AGE_US) ? NULL : "own estimate refused";
}

/* Every neighbour except the missing one broadcasts its true position. */
static void send_neighbours(pil_bench_t *b) {
  for (uint8_t j = 0; j < b->formation.n; j++) {
    if (is_neighbour(b, j) && j != b->missing) {
      const float *t = b->truth[j];
      (void)fc_test_send(&b->core, b->formation.id[j], t[0], t[1], t[2], NOW_US - P2P_AGE_US);
    }
  }
}

static bool near(float a, float b, float tol) { return fabsf(a - b) <= tol; }

/* Own error e and exact neighbours: sum_j Omega_ij (z_i - z_j) = -Omega_ii e, since the stress
 * rows sum to zero and Omega p = 0 (docs/afc_ral.md §1). */
static const char *check_velocity(const pil_bench_t *b, uint8_t status) {
  fc_setpoint_t sp;
  if (!fc_get_setpoint(&b->core, &sp) || sp.kind != FC_SETPOINT_VELOCITY || sp.status != status) {
    return "no velocity setpoint with the expected status";
  }
  const float *t = b->truth[b->own];
  const float k = (float)(-b->formation.gain * b->formation.weight[b->own][b->own]);
  const float ex = k * (b->own_estimate.x - t[0]);
  const float ey = k * (b->own_estimate.y - t[1]);
  if (!near(sp.velocity.x, ex, TOL_VEL) || !near(sp.velocity.y, ey, TOL_VEL) || sp.velocity.z != 0.0f) {
    return "velocity differs from -gain * Omega_ii * (own error)";
  }
  return NULL;
}

static bool near_truth(const pil_bench_t *b, const float *pos, uint8_t m) {
  for (size_t k = 0; k < b->formation.d; k++) {
    if (!near(pos[k], b->truth[m][k], TOL_POS)) {
      return false;
    }
  }
  return true;
}

/* --- AFC: one law execution (hybrid mode: the law runs at the start of a UWB event) ---------- */

static const char *setup_afc5(pil_bench_t *b) {
  use_five(b);
  return start_core(b, 4, FC_MODE_HYBRID, FC_NO_MISSING, true);
}

static const char *setup_afc7(pil_bench_t *b) {
  use_seven(b);
  return start_core(b, 4, FC_MODE_HYBRID, FC_NO_MISSING, true);
}

static void run_uwb_event(void *bench) {
  pil_bench_t *b = bench;
  fc_on_uwb_event(&b->core, NOW_US);
}

static const char *check_afc(const pil_bench_t *b) { return check_velocity(b, FC_SP_FULL); }

/* --- AFC + RAL: the law with neighbour 3 declared missing (fc.missingDrone) ------------------ */

static const char *setup_afc5_ral(pil_bench_t *b) {
  use_five(b);
  return start_core(b, 4, FC_MODE_HYBRID, 3, false);
}

static const char *check_afc_ral(const pil_bench_t *b) {
  fc_setpoint_t sp;
  if (!fc_get_setpoint(&b->core, &sp) || sp.status != FC_SP_RAL || sp.inferred != (1u << b->missing)) {
    return "setpoint status is not RAL with exactly the missing neighbour inferred";
  }
  if (!near_truth(b, b->core.ral_pos[b->missing], b->missing)) {
    return "inferred position differs from the missing neighbour's true position";
  }
  if (!near(sp.velocity.x, 0.0f, TOL_VEL) || !near(sp.velocity.y, 0.0f, TOL_VEL)) {
    return "velocity not zero in the exact formation";
  }
  return NULL;
}

/* --- RAL alone: fit G over the known neighbours and infer the missing one ------------------- */

static const char *setup_ral(pil_bench_t *b, uint8_t own, uint8_t missing) {
  b->own = own;
  b->missing = missing;
  return is_neighbour(b, missing) ? NULL : "the missing agent is not a neighbour of the DUT";
}

/* Drone 5 (0x26) of the thesis formation with drone 4 (0x20) missing: 3 known neighbours, d = 2. */
static const char *setup_ral_d2(pil_bench_t *b) {
  use_five(b);
  return setup_ral(b, 4, 3);
}

/* 3-D, 7 agents (complete graph): follower 4 with follower 5 missing: 5 known neighbours, d = 3. */
static const char *setup_ral_d3(pil_bench_t *b) {
  use_seven_3d(b);
  return setup_ral(b, 4, 5);
}

static void run_ral(void *bench) {
  pil_bench_t *b = bench;
  const uint8_t i = b->own;
  fc_ral_begin(&b->ral, b->formation.d);
  for (uint8_t j = 0; j < b->formation.n; j++) {
    if (is_neighbour(b, j) && j != b->missing) {
      fc_ral_add_known(&b->ral, b->nominal[i], b->truth[i], b->nominal[j], b->truth[j]);
    }
  }
  b->ral_status = fc_ral_solve(&b->ral);
  if (b->ral_status == FC_RAL_OK) {
    b->ral_status = fc_ral_infer(&b->ral, b->nominal[i], b->truth[i], b->nominal[b->missing], b->ral_out);
  }
}

static const char *check_ral(const pil_bench_t *b) {
  if (b->ral_status != FC_RAL_OK) {
    return fc_ral_status_name(b->ral_status);
  }
  return near_truth(b, b->ral_out, b->missing) ? NULL : "inferred position differs from the true position";
}

/* --- TDoA3: decode one anchor frame -------------------------------------------------------- */

static const char *setup_tdoa3(pil_bench_t *b) {
  memset(&b->tdoa3, 0, sizeof b->tdoa3);
  return NULL;
}

static void run_tdoa3(void *bench) {
  pil_bench_t *b = bench;
  b->tdoa3_status = uwb_tdoa3_decode(pil_tdoa3_frame, pil_tdoa3_frame_len, &b->tdoa3);
}

static const char *check_tdoa3(const pil_bench_t *b) {
  if (b->tdoa3_status != UWB_TDOA3_OK) {
    return uwb_tdoa3_strerror(b->tdoa3_status);
  }
  if (b->tdoa3.remote_count != pil_tdoa3_remotes || !b->tdoa3.has_position) {
    return "decoded frame lacks remote entries or the LPP position";
  }
  for (size_t r = 0; r < b->tdoa3.remote_count; r++) {
    if (!b->tdoa3.remotes[r].has_tof) {
      return "a remote entry without distance";
    }
  }
  return NULL;
}

/* --- P2P: handle one received frame (0x17 at its set-point) --------------------------------- */

/* Follower 0x26 of the 5-drone formation that has heard every neighbour once. */
static const char *setup_p2p(pil_bench_t *b, uint8_t mode) {
  use_five(b);
  const char *err = start_core(b, 4, mode, FC_NO_MISSING, true);
  if (err == NULL) {
    send_neighbours(b);
  }
  return err;
}

/* Hybrid mode: decode and store only (the law runs on the next UWB event). */
static const char *setup_p2p_store(pil_bench_t *b) { return setup_p2p(b, FC_MODE_HYBRID); }

/* The law of the previous event consumed the stored frame, so the new one supersedes nothing. */
static void prepare_p2p_store(pil_bench_t *b) { fc_on_uwb_event(&b->core, NOW_US - P2P_AGE_US); }

/* p2p mode (thesis Algorithm 3): decode, store, then the law. */
static const char *setup_p2p_law(pil_bench_t *b) { return setup_p2p(b, FC_MODE_P2P); }

static void run_p2p(void *bench) {
  pil_bench_t *b = bench;
  b->p2p_status = fc_handle_p2p(&b->core, pil_p2p_frame, pil_p2p_frame_len, NOW_US);
}

static const char *check_p2p_stored(const pil_bench_t *b) {
  const fc_neighbour_t *nb = &b->core.nb[0];
  if (b->p2p_status != FC_P2P_STORED) {
    return fc_p2p_status_name(b->p2p_status);
  }
  if (nb->rx_us != NOW_US) {
    return "stored with another receive time";
  }
  return near_truth(b, nb->pos, 0) ? NULL : "stored position differs from the frame's";
}

static const char *check_p2p_store(const pil_bench_t *b) {
  const char *err = check_p2p_stored(b);
  if (err == NULL && !b->core.nb[0].pending) {
    err = "frame not pending for the next law execution";
  }
  return err;
}

static const char *check_p2p_law(const pil_bench_t *b) {
  const char *err = check_p2p_stored(b);
  return err != NULL ? err : check_velocity(b, FC_SP_FULL);
}

const pil_case_t pil_cases[] = {
    {"afc5", "law, 5 drones (thesis), follower 0x26, 4 neighbours", setup_afc5, send_neighbours, run_uwb_event,
     check_afc},
    {"afc7", "law, 7 drones (Zhao), follower 0x26, 4 neighbours", setup_afc7, send_neighbours, run_uwb_event,
     check_afc},
    {"afc5_ral", "law + RAL, 5 drones, 0x26 with 0x20 missing", setup_afc5_ral, send_neighbours, run_uwb_event,
     check_afc_ral},
    {"ral_d2", "RAL fit + inference, d = 2, 3 known neighbours", setup_ral_d2, NULL, run_ral, check_ral},
    {"ral_d3", "RAL fit + inference, d = 3, 5 known neighbours", setup_ral_d3, NULL, run_ral, check_ral},
    {"tdoa3", "TDoA3 frame decode, 7 remotes + LPP", setup_tdoa3, NULL, run_tdoa3, check_tdoa3},
    {"p2p_store", "P2P frame handled, hybrid mode (decode + store)", setup_p2p_store, prepare_p2p_store,
     run_p2p, check_p2p_store},
    {"p2p_law", "P2P frame handled, p2p mode (store + law)", setup_p2p_law, NULL, run_p2p, check_p2p_law},
};

const size_t pil_case_count = sizeof pil_cases / sizeof pil_cases[0];
