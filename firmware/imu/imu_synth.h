/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * A BMI088 synthesised from the body's true state (PX4-HIL style: the simulator feeds the sensor
 * truth to the firmware). Portable C shared by cf-sitl and the Crazyflie app: no OS, no
 * allocation, no globals, time passed in; all state in imu_synth_t.
 *
 * Input: the latest body states (imu_body_t, from the bench's PLANT_STATE frames,
 * firmware/LINK_FRAMES.md §4): position, velocity, world acceleration without gravity,
 * body-to-world attitude quaternion, body angular rate. Output, one sample per call (the firmware
 * reads the BMI088 at 1 kHz, sensors_bmi088_bmp3xx.c): what the sensor measures, in physical units
 * and the Crazyflie's body frame (x forward, z up), BEFORE the firmware's own processing (gyro
 * bias calibration, accelerometer scale calibration, low-pass filters, axis conversion), which
 * the consumer applies:
 *   accelerometer (g) = R^T (a + g e_z) / g + zero-g offset + white noise
 *   gyro (deg/s)      = omega * 180 / pi + zero-rate offset + white noise
 * R is the body-to-world rotation, g = 9.81 m/s^2 (the firmware's GRAVITY_MAGNITUDE).
 *
 * Between states: a sample at time t uses the latest state received (s, s.t_us <= t: hold),
 * its acceleration and rate held and its attitude propagated by its rate over t - s.t_us (at most
 * IMU_PROPAGATE_MAX_US; beyond, the attitude is held too: a stalled link freezes the body rather
 * than spinning it). The caller hands each state over at its time (cf-sitl queues it for its DUT
 * time, the app takes it on arrival); a sample before the state's time uses it unpropagated.
 * Before any state: a level body at rest.
 *
 * Figures (BMI088 data sheet BST-BMI088-DS001, typical values), per axis, drawn from the seed:
 *   accelerometer: output noise density 175 ug/sqrt(Hz); zero-g offset +-20 mg (1 sigma, once
 *   per drone); gyro: output noise density 0.014 deg/s/sqrt(Hz); zero-rate offset +-1 deg/s
 *   (1 sigma, once per drone). White noise per sample: density x sqrt(rate / 2) (1 kHz: 500 Hz).
 * Not modelled: vibration, temperature drift, bias random walk, scale and cross-axis errors,
 * range saturation (+-24 g, +-2000 deg/s in the firmware's configuration) and quantisation (the
 * Crazyflie app applies both when it turns a sample into the chip's raw counts,
 * firmware/crazyflie/app/src/imu_plant.h).
 */
#ifndef IMU_SYNTH_H
#define IMU_SYNTH_H

#include <stdbool.h>
#include <stdint.h>

#define IMU_RATE_HZ 1000u
#define IMU_GRAVITY_MS2 9.81f              /* GRAVITY_MAGNITUDE */
#define IMU_ACC_DENSITY_G 175e-6f          /* g / sqrt(Hz) */
#define IMU_ACC_OFFSET_G 0.020f            /* g, zero-g offset (1 sigma) */
#define IMU_GYRO_DENSITY_DPS 0.014f        /* deg/s / sqrt(Hz) */
#define IMU_GYRO_OFFSET_DPS 1.0f           /* deg/s, zero-rate offset (1 sigma) */
#define IMU_NOISE_BANDWIDTH_HZ 500.0f      /* Nyquist of the 1 kHz samples */
#define IMU_PROPAGATE_MAX_US 100000u       /* attitude propagated at most 100 ms past a state */

typedef struct {
  uint64_t t_us;      /* DUT time of the state */
  float pos[3];       /* m, world */
  float vel[3];       /* m/s, world */
  float acc[3];       /* m/s^2, world, gravity not included */
  float q[4];         /* body-to-world, w x y z (normalised by imu_synth_set_body) */
  float omega[3];     /* rad/s, body */
} imu_body_t;

typedef struct {
  float acc_g[3];     /* specific force, g, body */
  float gyro_dps[3];  /* angular rate, deg/s, body */
} imu_sample_t;

typedef struct {
  uint64_t rng;               /* splitmix64 */
  bool has_spare;
  float spare;                /* second Box-Muller normal */
  bool noise;                 /* false: exact truth (no noise, no offsets) */
  float acc_offset_g[3];      /* zero-g offset of this drone */
  float gyro_offset_dps[3];   /* zero-rate offset of this drone */
  bool have_body;
  imu_body_t body;            /* the latest state */
  uint32_t bodies;            /* states received */
} imu_synth_t;

/* Offsets drawn from seed, noise on, no state yet. */
void imu_synth_init(imu_synth_t *s, uint32_t seed);
/* Noise and offsets on (default) or off (exact truth, for tests). */
void imu_synth_set_noise(imu_synth_t *s, bool on);
/* Whether imu_synth_set_body takes b: every field finite and the quaternion not zero. */
bool imu_synth_body_valid(const imu_body_t *b);
/* The latest body state; false (and ignored) unless imu_synth_body_valid(b). */
bool imu_synth_set_body(imu_synth_t *s, const imu_body_t *b);
/* One sample at DUT time now_us (see above). */
void imu_synth_sample(imu_synth_t *s, uint64_t now_us, imu_sample_t *out);
/* The noise-free sensor truth at now_us from state b (held and propagated as above). */
void imu_synth_truth(const imu_body_t *b, uint64_t now_us, imu_sample_t *out);

#endif
