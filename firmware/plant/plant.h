/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The flying plant: Crazyflie 2.1 rigid bodies flown by Bitcraze's own PID controller and
 * quadrotor power distribution, compiled from the pinned crazyflie-firmware tree (never copied).
 *
 * A body is a plain struct: its physical state, its motors, its setpoint, its noise generator and a
 * private copy of the controller's static state (Bitcraze keeps it in file-scope globals; the build
 * puts those objects' .data and .bss between two linker symbols and every step swaps the body's copy
 * in and out, so any number of bodies fly side by side without touching each other). Copying the
 * struct copies the whole body, which is how the Python side predicts ahead without committing.
 *
 * Not reentrant: the controller's state is swapped through one set of globals, so one thread at a
 * time steps bodies (the bench's loop does; each process loads its own copy of the library).
 *
 * The controller flies on an estimate: the true state with each body's est_error added to its
 * position and velocity (the caller sets it: the DUT's own Kalman estimate minus the truth; 0 = the
 * true state).
 *
 * Units SI, world frame x, y, z up; body frame x forward, y left, z up. The controller ticks at the
 * firmware's main-loop rate (1 kHz): attitude at 500 Hz, position at 100 Hz (stabilizer_types.h).
 */
#ifndef CF_PLANT_H
#define CF_PLANT_H

#include <stdint.h>

#define PLANT_CTL_STATE_MAX 4096u /* bytes of Bitcraze controller state a body keeps (checked) */
#define PLANT_TICK_HZ 1000u      /* RATE_MAIN_LOOP */

enum plant_mode {
    PLANT_HOVER = 0,    /* absolute position (x, y, z): a leader, take-off, hover */
    PLANT_VELOCITY = 1, /* world velocity (vx, vy, vz) */
    PLANT_VELOCITY_ZHOLD = 2 /* world velocity (vx, vy), absolute altitude z */
};

typedef struct {
    double wobble_force_n;    /* std of each axis of the force noise (Gauss-Markov), N */
    double wobble_torque_nm;  /* std of each axis of the torque noise (Gauss-Markov), N m */
    double wobble_tau_s;      /* correlation time of both (0 = white at the tick) */
    double wash_radius_m;     /* horizontal radius of a drone's propeller wash */
    double wash_height_m;     /* how far below a drone its wash reaches */
    double wash_force_ratio;  /* peak downward wash force over the weight of the drone below */
} plant_disturbance_t;

typedef struct {
    double pos[3], vel[3], acc[3]; /* acc: world, gravity not included */
    double quat[4];                /* body to world, w x y z */
    double omega[3];               /* body rad/s */
    double motor[4];               /* thrust of M1..M4, N (after the motor lag) */
    double setpoint[3];
    double est_error[6];           /* what the controller's estimate is off by: position (m), velocity (m/s) */
    int32_t mode;
    uint32_t tick;                 /* the body's stabilizer step */
    double wobble[6];              /* current force (N) and torque (N m) noise */
    uint64_t rng[2];               /* xorshift128+ state, from the scenario seed */
    uint8_t ctl[PLANT_CTL_STATE_MAX];
} plant_body_t;

/* Size of the controller state (bytes); 0 if it does not fit in PLANT_CTL_STATE_MAX. */
uint32_t plant_ctl_state_size(void);

/* A body at rest at pos (on the ground when pos[2] <= 0, else hovering with motors at hover
 * thrust), its controller initialised (controllerPidInit), its noise seeded. */
void plant_init(plant_body_t *body, const double pos[3], uint64_t seed);

/* Advance n bodies by ticks controller ticks each. modes and setpoints (n and n x 3), unless NULL,
 * are first set as by plant_set; est_errors (n x 6), unless NULL, become each body's est_error.
 * src (ns x 3, may be NULL when ns = 0) are the positions of other drones whose propeller wash acts
 * on these bodies too; within the batch every body washes every other. trace (ticks x n x 16, or
 * NULL) receives plant_get after each tick, out (n x 16, or NULL) after the last. */
void plant_step(plant_body_t *bodies, uint32_t n, uint32_t ticks, const plant_disturbance_t *dist,
                const int32_t *modes, const double *setpoints, const double *est_errors,
                const double *src, uint32_t ns, double *trace, double *out);

/* out (n x 16): pos, vel, acc, quat (w x y z), omega of each body. */
void plant_get(const plant_body_t *bodies, uint32_t n, double *out);

/* Each body's mode (enum plant_mode) and setpoint (n x 3). */
void plant_set(plant_body_t *bodies, uint32_t n, const int32_t *modes, const double *setpoints);

/* sizeof(plant_body_t), for the bindings. */
uint32_t plant_body_size(void);

#endif
