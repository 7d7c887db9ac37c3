/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Affine formation control law for a follower (docs/afc_ral.md §1):
 *     v_i = k * sum_j Omega_ij (z_i - z_j)
 * with Omega_ij the STRESS-MATRIX ENTRIES (off-diagonal = minus the edge weight), as fc.c does.
 * This is Zhao's law zdot = -Omega z; plugging stress entries into the edge-weight form (the
 * opposite sign) diverges. The result is a WORLD-frame velocity, optionally clamped in norm. */
#ifndef FC_AFC_H
#define FC_AFC_H

#include "fc_types.h"

typedef struct {
  float sum[FC_MAX_DIM];
  uint8_t d;
} fc_afc_t;

void fc_afc_begin(fc_afc_t *a, uint8_t d);
/* Accumulates Omega_ij (z_i - z_j) over the first d axes (into the term of agent i). */
void fc_afc_add(fc_afc_t *a, float weight, const float own_pos[FC_MAX_DIM], const float nb_pos[FC_MAX_DIM]);
/* v = gain * sum, scaled down to norm speed_limit when speed_limit > 0 and the norm exceeds it.
 * Axes beyond d are 0. */
void fc_afc_finish(const fc_afc_t *a, float gain, float speed_limit, float v[FC_MAX_DIM]);

#endif /* FC_AFC_H */
