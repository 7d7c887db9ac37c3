/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "commander.h"

#include <math.h>
#include <string.h>

enum { SP_STOP = 0, SP_POSITION = 7, SP_VELOCITY_WORLD = 8, SP_HOVER = 10 };
enum { META_NOTIFY_SETPOINT_STOP = 0 };
enum { LOC_CH_POSITION = 0, LOC_CH_GENERIC = 1, LOC_EXT_POSE = 8 };
enum { HL_LOCATION_MEM = 1, HL_TYPE_POLY4D = 0 };
enum {
  HL_SET_GROUP_MASK = 0,
  HL_STOP = 3,
  HL_GO_TO = 4,
  HL_START_TRAJECTORY = 5,
  HL_DEFINE_TRAJECTORY = 6,
  HL_TAKEOFF_2 = 7,
  HL_LAND_2 = 8,
  HL_GO_TO_2 = 12,
  HL_START_TRAJECTORY_2 = 13,
};
/* A Bitcraze poly4d piece as it lies in the trajectory memory: x, y, z, yaw (rad) polynomials of
 * degree 7, coefficients in ascending order, then the duration (s). */
#define POLY_COEFFS 8
#define POLY_AXES 4
#define PIECE_BYTES ((POLY_AXES * POLY_COEFFS + 1) * 4)
#define RAD_TO_DEG 57.29577951308232f

static float get_f32(const uint8_t *p)
{
  float f;
  memcpy(&f, p, sizeof(f));
  return f;
}

static bool finite3(const float v[3])
{
  return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]);
}

void sitl_body_init(sitl_body_t *b)
{
  memset(b, 0, sizeof(*b));
}

bool sitl_body_port(const crtp_packet_t *rx)
{
  return rx->port == CRTP_PORT_SETPOINT || rx->port == CRTP_PORT_SETPOINT_GENERIC ||
         rx->port == CRTP_PORT_LOCALIZATION || rx->port == SITL_CRTP_PORT_HL;
}

/* Piece k of trajectory t, or NULL if it does not lie inside the memory. */
static const uint8_t *piece(const sitl_hl_traj_t *t, unsigned k, const uint8_t *mem, size_t len)
{
  uint64_t at = (uint64_t)t->offset + (uint64_t)k * PIECE_BYTES; /* no overflow on 32 bits */
  return at + PIECE_BYTES <= (uint64_t)len ? mem + (size_t)at : NULL;
}

static float polyval(const uint8_t *coeffs, float t)
{
  float x = get_f32(coeffs + 4 * (POLY_COEFFS - 1));
  for (int i = POLY_COEFFS - 2; i >= 0; i--) {
    x = x * t + get_f32(coeffs + 4 * i);
  }
  return x;
}

/* Position and yaw (rad) of the trajectory at t_s of its own time (pieces in order; after the
 * last piece, its end). False if a piece lies outside the memory or is malformed. */
static bool traj_eval(const sitl_hl_traj_t *t, const uint8_t *mem, size_t len, float t_s, float out[4])
{
  for (unsigned k = 0; k < t->pieces; k++) {
    const uint8_t *p = piece(t, k, mem, len);
    if (p == NULL) {
      return false;
    }
    float duration = get_f32(p + 4 * POLY_AXES * POLY_COEFFS);
    if (!isfinite(duration) || duration < 0.0f) {
      return false;
    }
    if (t_s <= duration || k + 1u == t->pieces) {
      float tp = t_s < duration ? t_s : duration;
      for (unsigned a = 0; a < POLY_AXES; a++) {
        out[a] = polyval(p + 4 * POLY_COEFFS * a, tp);
      }
      return true;
    }
    t_s -= duration;
  }
  return false;
}

static void lag(float *p, float *v, float target, float decay, float dt)
{
  float next = target + (*p - target) * decay;
  *v = dt > 0.0f ? (next - *p) / dt : 0.0f;
  *p = next;
}

static void step(sitl_body_t *b, const uint8_t *traj_mem, size_t traj_len, uint64_t now_us)
{
  float dt = (float)(now_us - b->t_us) * 1e-6f;
  float before[3] = {b->pos[0], b->pos[1], b->pos[2]};
  b->t_us = now_us;
  float decay = expf(-dt / SITL_BODY_TAU_S);
  switch (b->mode) {
    case SITL_BODY_HOLD:
      memset(b->vel, 0, sizeof(b->vel));
      break;
    case SITL_BODY_VELOCITY:
      for (unsigned i = 0; i < 3; i++) {
        b->vel[i] = b->cmd[i];
        b->pos[i] += b->cmd[i] * dt;
      }
      b->yaw_deg += b->yaw_rate * dt;
      break;
    case SITL_BODY_HOVER: {
      /* the yaw rate is applied over the step, the body-frame velocity at the step's mean yaw */
      float yaw = (b->yaw_deg + 0.5f * b->yaw_rate * dt) / RAD_TO_DEG;
      float c = cosf(yaw), s = sinf(yaw);
      b->vel[0] = c * b->cmd[0] - s * b->cmd[1];
      b->vel[1] = s * b->cmd[0] + c * b->cmd[1];
      b->pos[0] += b->vel[0] * dt;
      b->pos[1] += b->vel[1] * dt;
      lag(&b->pos[2], &b->vel[2], b->cmd[2], decay, dt);
      b->yaw_deg += b->yaw_rate * dt;
      break;
    }
    case SITL_BODY_POSITION:
      for (unsigned i = 0; i < 3; i++) {
        lag(&b->pos[i], &b->vel[i], b->cmd[i], decay, dt);
      }
      break;
    case SITL_BODY_HL_LINEAR: {
      float el = (float)(now_us - b->hl_t0_us) * 1e-6f;
      float s = b->hl_duration_s > 0.0f && el < b->hl_duration_s ? el / b->hl_duration_s : 1.0f;
      float rate = s < 1.0f ? 1.0f / b->hl_duration_s : 0.0f;
      for (unsigned i = 0; i < 3; i++) {
        b->pos[i] = b->from[i] + (b->to[i] - b->from[i]) * s;
        b->vel[i] = (b->to[i] - b->from[i]) * rate;
      }
      b->yaw_deg = b->from_yaw + (b->to_yaw - b->from_yaw) * s;
      break;
    }
    case SITL_BODY_HL_TRAJECTORY: {
      float t_s = (float)(now_us - b->hl_t0_us) * 1e-6f / b->traj_timescale;
      float at[4];
      if (!traj_eval(&b->traj[b->traj_id], traj_mem, traj_len, t_s, at)) {
        b->mode = SITL_BODY_HOLD;
        memset(b->vel, 0, sizeof(b->vel));
        break;
      }
      for (unsigned i = 0; i < 3; i++) {
        float next = at[i] + b->traj_shift[i];
        b->vel[i] = (next - b->pos[i]) / dt;
        b->pos[i] = next;
      }
      b->yaw_deg = at[3] * RAD_TO_DEG;
      break;
    }
  }
  float dx = b->pos[0] - before[0], dy = b->pos[1] - before[1], dz = b->pos[2] - before[2];
  b->distance_m += sqrtf(dx * dx + dy * dy + dz * dz);
}

void sitl_body_advance(sitl_body_t *b, const uint8_t *traj_mem, size_t traj_len, uint64_t now_us)
{
  while (b->active && now_us > b->t_us) {
    uint64_t next = now_us - b->t_us > SITL_BODY_STEP_US ? b->t_us + SITL_BODY_STEP_US : now_us;
    step(b, traj_mem, traj_len, next);
  }
}

static void hold(sitl_body_t *b)
{
  b->mode = SITL_BODY_HOLD;
  memset(b->vel, 0, sizeof(b->vel));
}

void sitl_body_link_lost(sitl_body_t *b)
{
  hold(b);
}

static bool handle_generic_setpoint(sitl_body_t *b, const crtp_packet_t *rx)
{
  if (rx->size < 1) {
    return false;
  }
  uint8_t type = rx->data[0];
  if (type == SP_STOP) {
    hold(b);
    return true;
  }
  if ((type != SP_POSITION && type != SP_VELOCITY_WORLD && type != SP_HOVER) || rx->size < 17) {
    return false;
  }
  float f[4];
  for (unsigned i = 0; i < 4; i++) {
    f[i] = get_f32(&rx->data[1 + 4 * i]);
    if (!isfinite(f[i])) {
      return false;
    }
  }
  if (type == SP_POSITION) {
    b->mode = SITL_BODY_POSITION;
    memcpy(b->cmd, f, sizeof(b->cmd));
    b->yaw_deg = f[3];
    b->yaw_rate = 0.0f;
  } else if (type == SP_VELOCITY_WORLD) {
    b->mode = SITL_BODY_VELOCITY;
    memcpy(b->cmd, f, sizeof(b->cmd));
    b->yaw_rate = f[3];
  } else {
    b->mode = SITL_BODY_HOVER; /* vx, vy (body frame), yaw rate, z */
    b->cmd[0] = f[0];
    b->cmd[1] = f[1];
    b->cmd[2] = f[3];
    b->yaw_rate = f[2];
  }
  return true;
}

static void start_linear(sitl_body_t *b, const float to[3], float to_yaw_deg, float duration_s, uint64_t now_us)
{
  memcpy(b->from, b->pos, sizeof(b->from));
  memcpy(b->to, to, sizeof(b->to));
  b->from_yaw = b->yaw_deg;
  b->to_yaw = to_yaw_deg;
  b->hl_t0_us = now_us;
  b->hl_duration_s = duration_s;
  b->mode = SITL_BODY_HL_LINEAR;
}

static bool start_trajectory(sitl_body_t *b, uint8_t id, bool relative, bool reversed, float timescale,
                             uint64_t now_us, const uint8_t *mem, size_t len)
{
  float at[4];
  if (id >= SITL_HL_TRAJECTORIES || !b->traj[id].defined || reversed || !(timescale > 0.0f) ||
      !isfinite(timescale) || !traj_eval(&b->traj[id], mem, len, 0.0f, at)) {
    return false;
  }
  for (unsigned i = 0; i < 3; i++) {
    b->traj_shift[i] = relative ? b->pos[i] - at[i] : 0.0f;
  }
  b->traj_id = id;
  b->traj_timescale = timescale;
  b->hl_t0_us = now_us;
  b->mode = SITL_BODY_HL_TRAJECTORY;
  return true;
}

static bool handle_hl(sitl_body_t *b, const crtp_packet_t *rx, uint64_t now_us, const uint8_t *mem, size_t len)
{
  const uint8_t *d = rx->data;
  if (rx->size < 2) {
    return false;
  }
  switch (d[0]) {
    case HL_SET_GROUP_MASK:
      return true; /* one Crazyflie: every group is ours */
    case HL_STOP:
      hold(b);
      return true;
    case HL_TAKEOFF_2:
    case HL_LAND_2: { /* [cmd, mask, height, yaw (rad), use current yaw, duration] */
      if (rx->size < 15) {
        return false;
      }
      float height = get_f32(&d[2]), yaw = get_f32(&d[6]), duration = get_f32(&d[11]);
      float to[3] = {b->pos[0], b->pos[1], height};
      if (!isfinite(height) || !isfinite(yaw) || !isfinite(duration) || duration < 0.0f) {
        return false;
      }
      start_linear(b, to, d[10] != 0 ? b->yaw_deg : yaw * RAD_TO_DEG, duration, now_us);
      return true;
    }
    case HL_GO_TO:
    case HL_GO_TO_2: { /* [cmd, mask, relative, (linear,) x, y, z, yaw (rad), duration] */
      size_t at = d[0] == HL_GO_TO ? 3u : 4u;
      if (rx->size < at + 20u) {
        return false;
      }
      float to[3] = {get_f32(&d[at]), get_f32(&d[at + 4]), get_f32(&d[at + 8])};
      float yaw = get_f32(&d[at + 12]), duration = get_f32(&d[at + 16]);
      if (!finite3(to) || !isfinite(yaw) || !isfinite(duration) || duration < 0.0f) {
        return false;
      }
      bool relative = d[2] != 0;
      for (unsigned i = 0; i < 3 && relative; i++) {
        to[i] += b->pos[i];
      }
      start_linear(b, to, relative ? b->yaw_deg + yaw * RAD_TO_DEG : yaw * RAD_TO_DEG, duration, now_us);
      return true;
    }
    case HL_DEFINE_TRAJECTORY: { /* [cmd, id, location, type, offset u32, pieces] */
      if (rx->size < 9 || d[1] >= SITL_HL_TRAJECTORIES || d[2] != HL_LOCATION_MEM || d[3] != HL_TYPE_POLY4D) {
        return false; /* only uncompressed poly4d in the trajectory memory */
      }
      sitl_hl_traj_t *t = &b->traj[d[1]];
      memcpy(&t->offset, &d[4], sizeof(t->offset));
      t->pieces = d[8];
      t->defined = true;
      return true;
    }
    case HL_START_TRAJECTORY: /* [cmd, mask, relative, reversed, id, timescale] */
      return rx->size >= 9 && start_trajectory(b, d[4], d[2] != 0, d[3] != 0, get_f32(&d[5]), now_us, mem, len);
    case HL_START_TRAJECTORY_2: /* [cmd, mask, relative, relative yaw, reversed, id, timescale] */
      return rx->size >= 10 && start_trajectory(b, d[5], d[2] != 0, d[4] != 0, get_f32(&d[6]), now_us, mem, len);
    default:
      return false; /* spiral and the legacy takeoff / land: not supported */
  }
}

static bool handle_localization(sitl_body_t *b, const crtp_packet_t *rx)
{
  float p[3];
  if (rx->channel == LOC_CH_POSITION && rx->size >= 12) {
    for (unsigned i = 0; i < 3; i++) {
      p[i] = get_f32(&rx->data[4 * i]);
    }
  } else if (rx->channel == LOC_CH_GENERIC && rx->size >= 29 && rx->data[0] == LOC_EXT_POSE) {
    for (unsigned i = 0; i < 3; i++) {
      p[i] = get_f32(&rx->data[1 + 4 * i]);
    }
  } else {
    return false;
  }
  if (!finite3(p)) {
    return false;
  }
  memcpy(b->pos, p, sizeof(b->pos));
  return true;
}

void sitl_body_handle(sitl_body_t *b, const crtp_packet_t *rx, uint64_t now_us, const float start[3],
                      const uint8_t *traj_mem, size_t traj_len)
{
  if (!b->active) {
    b->active = true;
    b->t_us = now_us;
    memcpy(b->pos, start, sizeof(b->pos));
    memset(b->vel, 0, sizeof(b->vel));
  }
  sitl_body_advance(b, traj_mem, traj_len, now_us);
  bool ok;
  switch (rx->port) {
    case CRTP_PORT_SETPOINT: /* legacy RPYT: the body has no attitude; it holds */
      hold(b);
      ok = true;
      break;
    case CRTP_PORT_SETPOINT_GENERIC:
      if (rx->channel == 1) {
        ok = rx->size >= 1 && rx->data[0] == META_NOTIFY_SETPOINT_STOP;
        if (ok) {
          hold(b);
        }
      } else {
        ok = rx->channel == 0 && handle_generic_setpoint(b, rx);
      }
      break;
    case CRTP_PORT_LOCALIZATION:
      ok = handle_localization(b, rx);
      break;
    default:
      ok = rx->channel == 0 && handle_hl(b, rx, now_us, traj_mem, traj_len);
      break;
  }
  if (ok) {
    b->commands++;
  } else {
    b->refused++;
  }
}
