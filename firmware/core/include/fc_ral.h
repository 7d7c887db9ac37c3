/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Relative affine localisation (docs/afc_ral.md §6, the firmware form): with H the rows p_i - p_j and
 * X the rows z_i - z_j over the KNOWN neighbours j (nominal p, measured z),
 *     G = (H^T H)^-1 H^T X            (d x d, once per law execution)
 *     z_m = z_i - G^T (p_i - p_m)     (for every missing neighbour m)
 * computed with CMSIS-DSP (arm_mat_trans_f32, arm_mat_mult_f32, arm_mat_inverse_f32). H^T H is
 * checked BEFORE inversion; a refused fit never produces a position. */
#ifndef FC_RAL_H
#define FC_RAL_H

#include "fc_types.h"

/* H^T H with lambda_min <= FC_RAL_SPAN_TOL * lambda_max counts as rank deficient (the known
 * neighbours' nominal offsets do not span R^d); otherwise a condition number above FC_RAL_MAX_COND
 * is refused as ill-conditioned. float32 keeps about 7 digits, so cond <= 1e4 bounds the relative
 * error of G near 1e-3 in the worst case. */
#define FC_RAL_SPAN_TOL 1e-6
#define FC_RAL_MAX_COND 1e4

typedef enum {
  FC_RAL_OK = 0,
  FC_RAL_TOO_FEW,         /* fewer than d known neighbours */
  FC_RAL_NOT_SPANNING,    /* known neighbours' nominal offsets do not span R^d */
  FC_RAL_ILL_CONDITIONED, /* cond(H^T H) > FC_RAL_MAX_COND */
  FC_RAL_SINGULAR,        /* arm_mat_inverse_f32 reported ARM_MATH_SINGULAR */
  FC_RAL_MATH_ERROR,      /* another CMSIS status, a non-finite G or an out-of-range inference */
  FC_RAL_STATUS_COUNT
} fc_ral_status_t;

/* Workspace and result of one fit (row-major CMSIS buffers sized for the maxima). */
typedef struct {
  float h[FC_MAX_AGENTS * FC_MAX_DIM];  /* rows x d */
  float x[FC_MAX_AGENTS * FC_MAX_DIM];  /* rows x d */
  float ht[FC_MAX_DIM * FC_MAX_AGENTS]; /* d x rows */
  float hth[FC_MAX_DIM * FC_MAX_DIM];
  float hth_copy[FC_MAX_DIM * FC_MAX_DIM]; /* arm_mat_inverse_f32 overwrites its input */
  float inv[FC_MAX_DIM * FC_MAX_DIM];
  float htx[FC_MAX_DIM * FC_MAX_DIM];
  float g[FC_MAX_DIM * FC_MAX_DIM]; /* the result G */
  float cond;                       /* condition number of H^T H of the last solve (0 if none) */
  uint8_t d;
  uint8_t rows;
} fc_ral_t;

/* Starts a fit in d dimensions (2 or 3) with no known neighbours. */
void fc_ral_begin(fc_ral_t *r, uint8_t d);
/* Adds a known neighbour j of agent i: nominal p_i, p_j and measured z_i, z_j (first d axes). */
void fc_ral_add_known(fc_ral_t *r, const float own_nominal[FC_MAX_DIM], const float own_pos[FC_MAX_DIM],
                      const float nb_nominal[FC_MAX_DIM], const float nb_pos[FC_MAX_DIM]);
/* Checks H^T H and computes G. */
fc_ral_status_t fc_ral_solve(fc_ral_t *r);
/* After FC_RAL_OK: the inferred position of a missing neighbour with nominal p_m (first d axes of
 * out; the rest are 0). FC_RAL_MATH_ERROR when a coordinate comes out beyond 10 * FC_MAX_COORD
 * (a fit too sensitive to be meaningful); out must then not be used. */
fc_ral_status_t fc_ral_infer(const fc_ral_t *r, const float own_nominal[FC_MAX_DIM],
                             const float own_pos[FC_MAX_DIM], const float missing_nominal[FC_MAX_DIM],
                             float out[FC_MAX_DIM]);
/* d x d inverse through arm_mat_inverse_f32 (m is overwritten), mapping its status. */
fc_ral_status_t fc_ral_invert(uint8_t d, float *m, float *inv);

const char *fc_ral_status_name(fc_ral_status_t s);

#endif /* FC_RAL_H */
