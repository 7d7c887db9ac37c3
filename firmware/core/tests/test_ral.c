/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Relative affine localisation: exact noise-free inference for many affine maps (d = 2, 3),
 * every refusal with its counter and reason, silence-timeout detection, and no NaN anywhere. */
#include <math.h>
#include <string.h>

#include "check.h"
#include "fc_core.h"
#include "fc_test_tables.h"
#include "fc_tests.h"

/* z = A p + b for an n-row point set (A row-major d x d). */
static void affine(size_t d, const double *a, const double *b, const double *p, double *z) {
  for (size_t r = 0; r < d; r++) {
    z[r] = b[r];
    for (size_t k = 0; k < d; k++) {
      z[r] += a[r * d + k] * p[k];
    }
  }
}

static bool setpoint_finite(const fc_setpoint_t *sp) {
  return isfinite(sp->position.x) && isfinite(sp->position.y) && isfinite(sp->position.z) &&
         isfinite(sp->velocity.x) && isfinite(sp->velocity.y) && isfinite(sp->velocity.z);
}

static void unit_exact(void) {
  fc_check_case("ral unit: exact inference for random affine maps, d = 2 and 3");
  uint64_t seed = 20250101u;
  double worst = 0.0;
  double worst_g = 0.0;
  for (size_t d = 2; d <= 3; d++) {
    for (unsigned trial = 0; trial < 25; trial++) {
      double a[9];
      double b[3];
      for (size_t k = 0; k < d * d; k++) {
        a[k] = fc_test_uniform(&seed, -2.0, 2.0);
      }
      for (size_t k = 0; k < d; k++) {
        b[k] = fc_test_uniform(&seed, -3.0, 3.0);
      }
      const size_t known = d + 1u + trial % 4u;
      double p[FC_MAX_AGENTS][3] = {{0}};
      double z[FC_MAX_AGENTS][3] = {{0}};
      for (size_t i = 0; i <= known + 1u; i++) { /* own, known..., one missing */
        for (size_t k = 0; k < d; k++) {
          p[i][k] = fc_test_uniform(&seed, -2.0, 2.0);
        }
        affine(d, a, b, p[i], z[i]);
      }
      float pf[FC_MAX_AGENTS][3];
      float zf[FC_MAX_AGENTS][3];
      for (size_t i = 0; i < FC_MAX_AGENTS; i++) {
        for (size_t k = 0; k < 3; k++) {
          pf[i][k] = (float)p[i][k];
          zf[i][k] = (float)z[i][k];
        }
      }
      fc_ral_t r;
      fc_ral_begin(&r, (uint8_t)d);
      for (size_t j = 1; j <= known; j++) {
        fc_ral_add_known(&r, pf[0], zf[0], pf[j], zf[j]);
      }
      if (!CHECK_EQ(fc_ral_solve(&r), FC_RAL_OK)) {
        continue;
      }
      /* G = A^T exactly in the noise-free case */
      for (size_t k = 0; k < d; k++) {
        for (size_t c = 0; c < d; c++) {
          worst_g = fmax(worst_g, fabs((double)r.g[k * d + c] - a[c * d + k]));
        }
      }
      float out[3];
      CHECK_EQ(fc_ral_infer(&r, pf[0], zf[0], pf[known + 1u], out), FC_RAL_OK);
      for (size_t k = 0; k < d; k++) {
        worst = fmax(worst, fabs((double)out[k] - z[known + 1u][k]));
      }
      CHECK(d == 3u || out[2] == 0.0f);
    }
  }
  CHECK(worst < 1e-4);
  CHECK(worst_g < 1e-3);
}

static void unit_refusals(void) {
  fc_check_case("ral unit: refusals");
  const float own[3] = {0, 0, 0};
  const float zo[3] = {0, 0, 0};
  fc_ral_t r;
  fc_ral_begin(&r, 2);
  const float p1[3] = {1, 0, 0};
  fc_ral_add_known(&r, own, zo, p1, p1);
  CHECK_EQ(fc_ral_solve(&r), FC_RAL_TOO_FEW);
  const float p2[3] = {2, 0, 0};
  const float p3[3] = {-3, 0, 0};
  fc_ral_add_known(&r, own, zo, p2, p2);
  fc_ral_add_known(&r, own, zo, p3, p3);
  CHECK_EQ(fc_ral_solve(&r), FC_RAL_NOT_SPANNING); /* three neighbours on one line through own */
  const float skew1[3] = {1, 1, 0};
  const float skew2[3] = {-2.5f, -2.5f, 0};
  fc_ral_begin(&r, 2);
  fc_ral_add_known(&r, own, zo, skew1, skew1);
  fc_ral_add_known(&r, own, zo, skew2, skew2);
  CHECK_EQ(fc_ral_solve(&r), FC_RAL_NOT_SPANNING);
  const float near1[3] = {1, 0, 0};
  const float near2[3] = {2, 0.01f, 0};
  fc_ral_begin(&r, 2);
  fc_ral_add_known(&r, own, zo, near1, near1);
  fc_ral_add_known(&r, own, zo, near2, near2);
  CHECK_EQ(fc_ral_solve(&r), FC_RAL_ILL_CONDITIONED);
  CHECK(r.cond > 1e4f && r.cond < 1e6f);
  /* 3-D: four neighbours in one plane through own */
  fc_ral_begin(&r, 3);
  const float plane[4][3] = {{1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {-1, 2, 0}};
  for (size_t j = 0; j < 4; j++) {
    fc_ral_add_known(&r, own, zo, plane[j], plane[j]);
  }
  CHECK_EQ(fc_ral_solve(&r), FC_RAL_NOT_SPANNING);

  /* the CMSIS inverse's own singular status is mapped, not asserted */
  float zero[4] = {0, 0, 0, 0};
  float rank1[4] = {1, 2, 2, 4};
  float inv[4];
  CHECK_EQ(fc_ral_invert(2, zero, inv), FC_RAL_SINGULAR);
  CHECK_EQ(fc_ral_invert(2, rank1, inv), FC_RAL_SINGULAR);
  float ok[4] = {2, 0, 0, 4};
  CHECK_EQ(fc_ral_invert(2, ok, inv), FC_RAL_OK);
  CHECK(inv[0] == 0.5f && inv[3] == 0.25f);

  /* well conditioned but micrometre-scale nominal offsets against metre-scale measurements: the
   * inference lands beyond any meaningful position and is refused */
  fc_ral_begin(&r, 2);
  const float tiny[3][3] = {{1e-6f, 0, 0}, {0, 1e-6f, 0}, {1e-6f, 1e-6f, 0}};
  const float meas[3][3] = {{1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  for (size_t j = 0; j < 3; j++) {
    fc_ral_add_known(&r, own, zo, tiny[j], meas[j]);
  }
  CHECK_EQ(fc_ral_solve(&r), FC_RAL_OK);
  const float far_nominal[3] = {1, 1, 0};
  float out[3];
  CHECK_EQ(fc_ral_infer(&r, own, zo, far_nominal, out), FC_RAL_MATH_ERROR);
  for (int s = 0; s < FC_RAL_STATUS_COUNT; s++) {
    CHECK(fc_ral_status_name((fc_ral_status_t)s) != NULL);
  }
}

typedef struct {
  fc_core_t c;
  fc_test_formation_t f;
} rig_t;

/* A DUT core in hybrid mode with the formation uploaded. */
static void rig_init(rig_t *g, const fc_test_formation_t *f, uint8_t own_id) {
  g->f = *f;
  CHECK_EQ(fc_test_core(&g->c, own_id, f, FC_MODE_HYBRID), FC_TABLE_OK);
}

/* Everyone at z = A p + b: agent j's frame at time t (unless it is `skip`), the DUT's estimate. */
static void rig_place(rig_t *g, const double *a, const double *b, size_t skip, uint64_t t) {
  const fc_table_t *tab = fc_active_table(&g->c);
  for (size_t j = 0; j < g->f.n; j++) {
    double z[3] = {0, 0, 1.5};
    affine(g->f.d, a, b, g->f.nominal[j], z);
    if (j == tab->own) {
      fc_set_own_estimate(&g->c, (fc_vec3_t){(float)z[0], (float)z[1], (float)z[2]}, t);
    } else if (j != skip) {
      fc_test_send(&g->c, g->f.id[j], z[0], z[1], z[2], t);
    }
  }
}

static fc_setpoint_t rig_run(rig_t *g, uint64_t t) {
  fc_on_uwb_event(&g->c, t);
  fc_setpoint_t sp;
  memset(&sp, 0, sizeof sp);
  CHECK(fc_get_setpoint(&g->c, &sp));
  CHECK(setpoint_finite(&sp));
  return sp;
}

static void core_exact(void) {
  fc_check_case("ral in the core: inferred position equals the affine image (2-D and 3-D)");
  static const double maps2[4][4] = {{0.67, 0, 0, 1}, {0.8, -0.6, 0.6, 0.8}, {1.2, 0.4, 0, 0.7}, {-1, 0, 0, 1}};
  static const double shifts2[4][2] = {{-0.34, 0}, {0.5, -0.2}, {-1, 1}, {0.3, 0.3}};
  static rig_t g;
  fc_test_formation_t f;
  fc_test_five(&f);
  double worst = 0.0;
  for (size_t m = 0; m < 4; m++) {
    rig_init(&g, &f, 0x26);
    g.c.params.missing_index = 3;
    rig_place(&g, maps2[m], shifts2[m], 99, 1000);
    /* 0x20 keeps broadcasting a drifted position: ignored while declared missing */
    CHECK_EQ(fc_test_send(&g.c, 0x20, 3.0, 3.0, 1.5, 1000), FC_P2P_IGNORED_MISSING);
    const fc_setpoint_t sp = rig_run(&g, 2000);
    CHECK_EQ(sp.status, FC_SP_RAL);
    CHECK_EQ(sp.inferred, 1u << 3);
    double want[3];
    affine(2, maps2[m], shifts2[m], f.nominal[3], want);
    worst = fmax(worst, fmax(fabs((double)g.c.ral_pos[3][0] - want[0]), fabs((double)g.c.ral_pos[3][1] - want[1])));
    /* everyone sits at an affine image of nominal: an equilibrium, so the command is ~0 */
    CHECK(fabs(sp.velocity.x) < 1e-5 && fabs(sp.velocity.y) < 1e-5);
  }
  CHECK(worst < 1e-4);
  CHECK_EQ(g.c.stats.ral[FC_RAL_OK], 1);

  /* Off the formation by delta, the full law gives v = -Omega_55 delta, and RAL gives
   * v = -g delta with g = Omega_55 + Omega_54 (1 - sum(alpha)), alpha = H (H^T H)^-1 (p_5 - p_4)
   * the LS coefficients (docs/afc_ral.md §6: alpha = (-0.222, 1.111, -0.778), g = 0.106). */
  const double a[4] = {0.67, 0, 0, 1};
  const double b[2] = {-0.34, 0};
  rig_init(&g, &f, 0x26);
  rig_place(&g, a, b, 99, 1000);
  const double delta[2] = {0.51, -0.3};
  fc_set_own_estimate(&g.c, (fc_vec3_t){.x = (float)(-1.01 + delta[0]), .y = (float)(-1.0 + delta[1]), .z = 1.5f},
                      1000);
  const fc_setpoint_t full = rig_run(&g, 2000);
  CHECK_EQ(full.status, FC_SP_FULL);
  CHECK_NEAR(full.velocity.x, -f.weight[4][4] * delta[0], 1e-5);
  CHECK_NEAR(full.velocity.y, -f.weight[4][4] * delta[1], 1e-5);
  g.c.params.missing_index = 3;
  const fc_setpoint_t ral = rig_run(&g, 3000);
  CHECK_EQ(ral.status, FC_SP_RAL);
  double h[3][2];
  double hth[2][2] = {{0, 0}, {0, 0}};
  for (size_t j = 0; j < 3; j++) {
    for (size_t k = 0; k < 2; k++) {
      h[j][k] = f.nominal[4][k] - f.nominal[j][k];
    }
    for (size_t r = 0; r < 2; r++) {
      for (size_t k = 0; k < 2; k++) {
        hth[r][k] += h[j][r] * h[j][k];
      }
    }
  }
  const double det = hth[0][0] * hth[1][1] - hth[0][1] * hth[1][0];
  const double hm[2] = {f.nominal[4][0] - f.nominal[3][0], f.nominal[4][1] - f.nominal[3][1]};
  const double y[2] = {(hth[1][1] * hm[0] - hth[0][1] * hm[1]) / det, (hth[0][0] * hm[1] - hth[1][0] * hm[0]) / det};
  double alpha[3];
  double sum_alpha = 0.0;
  for (size_t j = 0; j < 3; j++) {
    alpha[j] = h[j][0] * y[0] + h[j][1] * y[1];
    sum_alpha += alpha[j];
  }
  CHECK_NEAR(alpha[0], -0.222, 1e-3);
  CHECK_NEAR(alpha[1], 1.111, 1e-3);
  CHECK_NEAR(alpha[2], -0.778, 1e-3);
  const double gain_ral = f.weight[4][4] + f.weight[4][3] * (1.0 - sum_alpha);
  CHECK_NEAR(gain_ral, 0.106, 1e-3);
  CHECK_NEAR(ral.velocity.x, -gain_ral * delta[0], 1e-5);
  CHECK_NEAR(ral.velocity.y, -gain_ral * delta[1], 1e-5);

  fc_test_formation_t f3;
  fc_test_seven_3d(&f3);
  const double a3[9] = {0.9, -0.2, 0.1, 0.3, 1.1, 0.0, -0.1, 0.2, 0.8};
  const double b3[3] = {0.4, -0.7, 1.2};
  rig_init(&g, &f3, 0x36);
  g.c.params.missing_index = 5;
  rig_place(&g, a3, b3, 99, 1000);
  const fc_setpoint_t sp3 = rig_run(&g, 2000);
  CHECK_EQ(sp3.status, FC_SP_RAL);
  double want3[3];
  affine(3, a3, b3, f3.nominal[5], want3);
  for (size_t k = 0; k < 3; k++) {
    CHECK_NEAR(g.c.ral_pos[5][k], want3[k], 1e-4);
  }
}

static void core_refusals(void) {
  fc_check_case("ral in the core: refusals hold, with counters and reasons");
  static rig_t g;
  fc_test_formation_t f;
  fc_test_five(&f);

  /* nothing heard yet: every neighbour unknown (never at the origin), too few known */
  rig_init(&g, &f, 0x26);
  fc_set_own_estimate(&g.c, (fc_vec3_t){.x = 0.3f, .y = 0.3f, .z = 1.5f}, 0);
  fc_setpoint_t sp = rig_run(&g, 100);
  CHECK_EQ(sp.status, FC_SP_HOLD);
  CHECK_EQ(sp.ral_status, FC_RAL_TOO_FEW);
  CHECK_EQ(sp.inferred, 0x0F);
  CHECK(sp.velocity.x == 0.0f && sp.velocity.y == 0.0f && sp.z_hold && sp.position.z == 1.5f);

  /* one neighbour heard: still too few */
  fc_test_send(&g.c, 0x17, 1, 0, 1.5, 200);
  sp = rig_run(&g, 300);
  CHECK_EQ(sp.ral_status, FC_RAL_TOO_FEW);
  CHECK_EQ(g.c.stats.ral[FC_RAL_TOO_FEW], 2);

  /* exactly d = 2 known: the fit is exact and the command is identically zero (flagged) */
  fc_test_send(&g.c, 0x18, 2.5, -3.0, 1.5, 400);
  sp = rig_run(&g, 500);
  CHECK_EQ(sp.status, FC_SP_RAL_DEGENERATE);
  CHECK_EQ(sp.ral_status, FC_RAL_OK);
  CHECK(fabs(sp.velocity.x) < 1e-5 && fabs(sp.velocity.y) < 1e-5);
  CHECK_EQ(g.c.stats.ral_degenerate, 1);

  /* collinear known neighbours: follower 0x23 of the collinear formation without 0x24 */
  fc_test_formation_t fl;
  fc_test_collinear(&fl);
  static rig_t gl;
  rig_init(&gl, &fl, 0x23);
  gl.c.params.missing_index = 4;
  const double id2[4] = {1, 0, 0, 1};
  const double none[2] = {0, 0};
  rig_place(&gl, id2, none, 99, 0);
  fc_set_own_estimate(&gl.c, (fc_vec3_t){.x = 1.2f, .y = 0.4f, .z = 1.0f}, 0);
  sp = rig_run(&gl, 10);
  CHECK_EQ(sp.status, FC_SP_HOLD);
  CHECK_EQ(sp.ral_status, FC_RAL_NOT_SPANNING);
  CHECK_EQ(gl.c.stats.ral[FC_RAL_NOT_SPANNING], 1);
  CHECK_EQ(gl.c.stats.ral_refusals, 1);
  CHECK(sp.velocity.x == 0.0f && sp.velocity.y == 0.0f);
  /* with every neighbour known the same DUT runs the plain law */
  gl.c.params.missing_index = FC_NO_MISSING;
  rig_place(&gl, id2, none, 99, 20);
  fc_set_own_estimate(&gl.c, (fc_vec3_t){.x = 1.2f, .y = 0.4f, .z = 1.0f}, 20);
  sp = rig_run(&gl, 30);
  CHECK_EQ(sp.status, FC_SP_FULL);
  CHECK(fabs(sp.velocity.x) > 0.01);

  /* nearly collinear known neighbours: follower (1, 0.005) knowing only (0, 0) and (2, 0) */
  static const double bent[5][2] = {{0, 0}, {2, 0}, {0, 2}, {1, 0.005}, {1.5, 1.5}};
  fc_test_formation_t fb;
  fc_test_begin(&fb, 5, 2, 0x50, 3, &bent[0][0]);
  fc_test_projector_stress(&fb);
  static rig_t gb;
  rig_init(&gb, &fb, 0x53);
  gb.c.params.missing_index = 4;
  fc_test_send(&gb.c, 0x50, 0.0, 0.0, 1.0, 0);
  fc_test_send(&gb.c, 0x51, 2.0, 0.0, 1.0, 0); /* 0x52 never heard */
  fc_set_own_estimate(&gb.c, (fc_vec3_t){.x = 1.0f, .y = 0.1f, .z = 1.0f}, 0);
  sp = rig_run(&gb, 10);
  CHECK_EQ(sp.status, FC_SP_HOLD);
  CHECK_EQ(sp.ral_status, FC_RAL_ILL_CONDITIONED);
  CHECK_EQ(sp.inferred, (1u << 2) | (1u << 4));
  CHECK_EQ(gb.c.stats.ral[FC_RAL_ILL_CONDITIONED], 1);

  CHECK_EQ(g.c.stats.ral_refusals, 2);
  CHECK_EQ(g.c.stats.setpoints, 3);
}

static void core_timeout(void) {
  fc_check_case("ral in the core: silence timeout and forgetting a declared-missing drone");
  static rig_t g;
  fc_test_formation_t f;
  fc_test_five(&f);
  const double a[4] = {0.67, 0, 0, 1};
  const double b[2] = {-0.34, 0};
  rig_init(&g, &f, 0x26);
  g.c.params.missing_timeout_ms = 200;
  rig_place(&g, a, b, 99, 0);
  CHECK_EQ(rig_run(&g, 150000).status, FC_SP_FULL);
  rig_place(&g, a, b, 3, 100000); /* everyone but 0x20 refreshed */
  CHECK_EQ(rig_run(&g, 200000).status, FC_SP_FULL); /* 0x20 silent exactly 200 ms: not yet */
  fc_setpoint_t sp = rig_run(&g, 200001);
  CHECK_EQ(sp.status, FC_SP_RAL);
  CHECK_EQ(sp.inferred, 1u << 3);
  fc_test_send(&g.c, 0x20, -1.01, 1.0, 1.5, 300000); /* heard again */
  CHECK_EQ(rig_run(&g, 300000).status, FC_SP_FULL);
  g.c.params.missing_timeout_ms = 0; /* off: silence alone never makes a drone missing */
  CHECK_EQ(rig_run(&g, 90000000).status, FC_SP_FULL);

  /* declaring 0x20 missing forgets its position: after the declaration is lifted it is unknown
   * (inferred) until it is heard again, never used stale */
  g.c.params.missing_index = 3;
  CHECK_EQ(rig_run(&g, 90000100).status, FC_SP_RAL);
  g.c.params.missing_index = FC_NO_MISSING;
  sp = rig_run(&g, 90000200);
  CHECK_EQ(sp.status, FC_SP_RAL);
  CHECK_EQ(sp.inferred, 1u << 3);
  fc_test_send(&g.c, 0x20, -1.01, 1.0, 1.5, 90000300);
  CHECK_EQ(rig_run(&g, 90000400).status, FC_SP_FULL);
}

void test_ral(void) {
  unit_exact();
  unit_refusals();
  core_exact();
  core_refusals();
  core_timeout();
}
