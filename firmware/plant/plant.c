/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The flying plant (plant.h): a Crazyflie 2.1 rigid body, Bitcraze's controller and power
 * distribution (compiled from the pinned crazyflie-firmware), motor lag, drag and disturbances.
 *
 * Documented simplifications:
 * - the controller's state estimate is the body's true state with the body's est_error added to
 *   its position and velocity (hil/flight.py sets it from the DUT's logged Kalman estimate; the
 *   estimator runs in cf-sitl, not here); its acceleration, attitude and rates are the true ones
 *   (hil/flight.py gives the measured size of what that leaves out);
 * - battery compensation is ideal (CONFIG_ENABLE_THRUST_BAT_COMPENSATED: motors.c turns a PWM
 *   ratio into thrust = ratio * THRUST_MAX at any voltage, so the thrust is exactly that);
 * - drag is linear in the velocity at the hover rotor speed (Förster 2015 identifies it as
 *   proportional to the sum of the rotor speeds times the velocity);
 * - the ground is a floor at z = 0 that stops the body, level, until its thrust lifts it.
 */
#include "plant.h"

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <string.h>

#include "controller_pid.h"
#include "platform_defaults.h"
#include "power_distribution.h"
#include "stabilizer_types.h"

/* -- Constants, each with its source ------------------------------------------------------------ */
/* Mass: Bitcraze's Crazyflie 2.1 datasheet, 27 g take-off weight (the pinned tree's
 * PID_VEL_THRUST_BASE, 36000 of 65535 at THRUST_MAX per motor, lifts 26.9 g: consistent). */
#define MASS_KG 0.027
#define GRAVITY 9.81
/* Inertia: Förster 2015, "System identification of the Crazyflie 2.0 nano quadrocopter", ETH
 * Zurich bachelor thesis, chapter 2 "Inertia" (kg m^2). */
#define IXX 1.395e-5
#define IYY 1.436e-5
#define IZZ 2.173e-5
/* Arm length, per-motor thrust range and thrust-to-torque ratio: the pinned tree's
 * platform_defaults.h (ARM_LENGTH 0.046 m) and platform_defaults_cf2.h (Crazyflie 2.1+
 * propellers, the cf2_defconfig default: THRUST_MAX 0.12 N, THRUST_MIN 0.0128 N,
 * THRUST2TORQUE 0.00699 m), the constants power_distribution_quadrotor.c mixes with. The C
 * macros themselves are used below so the plant follows the tree. */
#define ARM_M ((double)ARM_LENGTH * 0.707106781)
/* Motor lag: first-order, time constant 15 ms: an order-of-magnitude ASSUMPTION for the brushed
 * 7 mm motors (Förster 2015 identifies the motors' transfer function; its value is not checked
 * here). */
#define MOTOR_TAU_S 0.015
/* Linear drag: Förster 2015 (drag chapter), K_aero = diag(9.1785e-7, 9.1785e-7, 10.311e-7) kg/rad
 * times the sum of the four rotor speeds. At hover that sum is about 7000 rad/s: Bitcraze's thrust
 * investigation (wiki misc:investigations:thrust) measured 24.4 g of thrust at 15 924 rpm and
 * 28.6 g at 17 174 rpm, so 27 g needs about 16 700 rpm, 1750 rad/s per rotor. */
#define ROTOR_SUM_HOVER 7000.0
#define DRAG_XY (9.1785e-7 * ROTOR_SUM_HOVER)
#define DRAG_Z (10.311e-7 * ROTOR_SUM_HOVER)
#define SUBSTEPS 1u /* physics steps per controller tick: semi-implicit Euler at 1 kHz (the rate loop's
                       * closed-loop bandwidth is about 120 rad/s, so omega h ~ 0.12) */


/* -- Bitcraze's state: the objects' .data and .bss, renamed by plant.mk ------------------------ */
extern char __start_cfctl_data[], __stop_cfctl_data[];
extern char __start_cfctl_bss[], __stop_cfctl_bss[];
/* The stabilizer's control_t (static in Bitcraze's stabilizer.c, kept between ticks): swapped with
 * the controller's own state. */
static control_t s_control __attribute__((section("cfctl_data"))) = {0};

static uint8_t s_pristine[PLANT_CTL_STATE_MAX];
static bool s_have_pristine;
static double s_motor_alpha; /* 1 - exp(-h / MOTOR_TAU_S) over one physics step, set by plant_init */

static uint32_t data_size(void) { return (uint32_t)(__stop_cfctl_data - __start_cfctl_data); }
static uint32_t bss_size(void) { return (uint32_t)(__stop_cfctl_bss - __start_cfctl_bss); }

uint32_t plant_ctl_state_size(void)
{
    uint32_t size = data_size() + bss_size();
    return size <= PLANT_CTL_STATE_MAX ? size : 0u;
}

static void ctl_load(const uint8_t *from)
{
    memcpy(__start_cfctl_data, from, data_size());
    memcpy(__start_cfctl_bss, from + data_size(), bss_size());
}

static void ctl_save(uint8_t *to)
{
    memcpy(to, __start_cfctl_data, data_size());
    memcpy(to + data_size(), __start_cfctl_bss, bss_size());
}

/* -- Noise: xorshift128+ and Box-Muller ------------------------------------------------------ */
static uint64_t splitmix(uint64_t *x)
{
    uint64_t z = (*x += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static double uniform(uint64_t s[2])
{
    uint64_t a = s[0];
    const uint64_t b = s[1];
    s[0] = b;
    a ^= a << 23;
    s[1] = a ^ b ^ (a >> 17) ^ (b >> 26);
    return ((double)((s[1] + b) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

/* Two independent standard normal draws (Box-Muller). */
static void gauss2(uint64_t s[2], double out[2])
{
    const double r = sqrt(-2.0 * log(uniform(s))), phi = 6.283185307179586 * uniform(s);
    out[0] = r * cos(phi);
    out[1] = r * sin(phi);
}

/* -- The body ---------------------------------------------------------------------------------- */
void plant_init(plant_body_t *body, const double pos[3], uint64_t seed)
{
    if (!s_have_pristine) {
        ctl_save(s_pristine);
        s_have_pristine = true;
        s_motor_alpha = 1.0 - exp(-1.0 / (PLANT_TICK_HZ * SUBSTEPS * MOTOR_TAU_S));
    }
    memset(body, 0, sizeof *body);
    for (int a = 0; a < 3; a++) {
        body->pos[a] = pos[a];
        body->setpoint[a] = pos[a];
    }
    body->quat[0] = 1.0;
    const double hover = pos[2] > 0.0 ? MASS_KG * GRAVITY / 4.0 : 0.0;
    for (int m = 0; m < 4; m++) {
        body->motor[m] = hover;
    }
    body->mode = PLANT_HOVER;
    uint64_t x = seed;
    body->rng[0] = splitmix(&x);
    body->rng[1] = splitmix(&x);
    ctl_load(s_pristine);
    controllerPidInit();
    powerDistributionInit();
    ctl_save(body->ctl);
}

static void rotate(const double q[4], const double v[3], double out[3])
{
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    out[0] = (1 - 2 * (y * y + z * z)) * v[0] + 2 * (x * y - w * z) * v[1] + 2 * (x * z + w * y) * v[2];
    out[1] = 2 * (x * y + w * z) * v[0] + (1 - 2 * (x * x + z * z)) * v[1] + 2 * (y * z - w * x) * v[2];
    out[2] = 2 * (x * z - w * y) * v[0] + 2 * (y * z + w * x) * v[1] + (1 - 2 * (x * x + y * y)) * v[2];
}

static void controller_inputs(const plant_body_t *b, setpoint_t *sp, state_t *st, sensorData_t *sens)
{
    memset(sp, 0, sizeof *sp);
    memset(st, 0, sizeof *st);
    memset(sens, 0, sizeof *sens);
    sp->velocity_body = false;
    if (b->mode == PLANT_HOVER) {
        sp->mode.x = sp->mode.y = sp->mode.z = modeAbs;
        sp->position.x = (float)b->setpoint[0];
        sp->position.y = (float)b->setpoint[1];
        sp->position.z = (float)b->setpoint[2];
        sp->mode.yaw = modeAbs; /* cflib send_position_setpoint, yaw 0 */
    } else {
        sp->mode.x = sp->mode.y = modeVelocity;
        sp->velocity.x = (float)b->setpoint[0];
        sp->velocity.y = (float)b->setpoint[1];
        if (b->mode == PLANT_VELOCITY_ZHOLD) {
            sp->mode.z = modeAbs;
            sp->position.z = (float)b->setpoint[2];
        } else {
            sp->mode.z = modeVelocity;
            sp->velocity.z = (float)b->setpoint[2];
        }
        sp->mode.yaw = modeVelocity; /* cflib send_velocity_world_setpoint, yaw rate 0 */
    }
    const double w = b->quat[0], x = b->quat[1], y = b->quat[2], z = b->quat[3];
    const double roll = atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y));
    double sinp = 2 * (w * y - z * x);
    sinp = sinp > 1.0 ? 1.0 : sinp < -1.0 ? -1.0 : sinp;
    const double pitch = asin(sinp);
    const double yaw = atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
    const double deg = 57.29577951308232;
    /* Legacy CF2 convention of state_t: pitch inverted (stabilizer_types.h). */
    st->attitude.roll = (float)(roll * deg);
    st->attitude.pitch = (float)(-pitch * deg);
    st->attitude.yaw = (float)(yaw * deg);
    st->attitudeQuaternion.w = (float)w;
    st->attitudeQuaternion.x = (float)x;
    st->attitudeQuaternion.y = (float)y;
    st->attitudeQuaternion.z = (float)z;
    st->position.x = (float)(b->pos[0] + b->est_error[0]);
    st->position.y = (float)(b->pos[1] + b->est_error[1]);
    st->position.z = (float)(b->pos[2] + b->est_error[2]);
    st->velocity.x = (float)(b->vel[0] + b->est_error[3]);
    st->velocity.y = (float)(b->vel[1] + b->est_error[4]);
    st->velocity.z = (float)(b->vel[2] + b->est_error[5]);
    st->acc.x = (float)(b->acc[0] / GRAVITY);
    st->acc.y = (float)(b->acc[1] / GRAVITY);
    st->acc.z = (float)(b->acc[2] / GRAVITY);
    sens->gyro.x = (float)(b->omega[0] * deg);
    sens->gyro.y = (float)(b->omega[1] * deg);
    sens->gyro.z = (float)(b->omega[2] * deg);
    /* What the accelerometer senses, in g: the specific force in the body frame. */
    const double inv[4] = {w, -x, -y, -z};
    const double specific[3] = {b->acc[0], b->acc[1], b->acc[2] + GRAVITY};
    double body_acc[3];
    rotate(inv, specific, body_acc);
    sens->acc.x = (float)(body_acc[0] / GRAVITY);
    sens->acc.y = (float)(body_acc[1] / GRAVITY);
    sens->acc.z = (float)(body_acc[2] / GRAVITY);
}

/* Downward wash force on a body at p from a drone at src. */
static double wash(const double p[3], const double src[3], const plant_disturbance_t *d)
{
    const double dz = src[2] - p[2];
    if (d->wash_force_ratio <= 0.0 || !(dz > 0.0) || dz >= d->wash_height_m) {
        return 0.0;
    }
    const double r = hypot(src[0] - p[0], src[1] - p[1]);
    if (r >= d->wash_radius_m) {
        return 0.0;
    }
    return d->wash_force_ratio * MASS_KG * GRAVITY * (1.0 - r / d->wash_radius_m)
           * (1.0 - dz / d->wash_height_m);
}

static void physics(plant_body_t *b, const uint16_t pwm[4], const double extra_force[3], const double torque_noise[3])
{
    const double h = 1.0 / (PLANT_TICK_HZ * SUBSTEPS);
    const double alpha = s_motor_alpha;
    for (uint32_t s = 0; s < SUBSTEPS; s++) {
        double f[4];
        for (int m = 0; m < 4; m++) {
            double cmd = pwm[m] / 65535.0 * (double)THRUST_MAX;
            cmd = cmd < (double)THRUST_MIN ? 0.0 : cmd; /* motors.c: below THRUST_MIN the motor stops */
            b->motor[m] += (cmd - b->motor[m]) * alpha;
            f[m] = b->motor[m];
        }
        /* M1 front right, M2 back right, M3 back left, M4 front left; M1 and M3 clockwise
         * (the signs of power_distribution_quadrotor.c's force-torque mixer). */
        const double tau[3] = {
            ARM_M * (f[2] + f[3] - f[0] - f[1]) + torque_noise[0],
            ARM_M * (f[1] + f[2] - f[0] - f[3]) + torque_noise[1],
            (double)THRUST2TORQUE * (f[1] + f[3] - f[0] - f[2]) + torque_noise[2],
        };
        const double thrust_body[3] = {0.0, 0.0, f[0] + f[1] + f[2] + f[3]};
        double thrust[3];
        rotate(b->quat, thrust_body, thrust);
        const double drag[3] = {DRAG_XY, DRAG_XY, DRAG_Z};
        for (int a = 0; a < 3; a++) {
            b->acc[a] = (thrust[a] - drag[a] * b->vel[a] + extra_force[a]) / MASS_KG - (a == 2 ? GRAVITY : 0.0);
        }
        const double *o = b->omega;
        const double jw[3] = {IXX * o[0], IYY * o[1], IZZ * o[2]};
        const double dw[3] = {
            (tau[0] - (o[1] * jw[2] - o[2] * jw[1])) / IXX,
            (tau[1] - (o[2] * jw[0] - o[0] * jw[2])) / IYY,
            (tau[2] - (o[0] * jw[1] - o[1] * jw[0])) / IZZ,
        };
        for (int a = 0; a < 3; a++) {
            b->vel[a] += b->acc[a] * h;
            b->pos[a] += b->vel[a] * h;
            b->omega[a] += dw[a] * h;
        }
        /* q <- q (x) exp(omega h / 2), renormalised */
        const double hx = 0.5 * h * b->omega[0], hy = 0.5 * h * b->omega[1], hz = 0.5 * h * b->omega[2];
        const double q0 = b->quat[0], q1 = b->quat[1], q2 = b->quat[2], q3 = b->quat[3];
        double q[4] = {
            q0 - q1 * hx - q2 * hy - q3 * hz,
            q1 + q0 * hx + q2 * hz - q3 * hy,
            q2 + q0 * hy - q1 * hz + q3 * hx,
            q3 + q0 * hz + q1 * hy - q2 * hx,
        };
        const double norm = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        for (int k = 0; k < 4; k++) {
            b->quat[k] = q[k] / norm;
        }
        if (b->pos[2] <= 0.0 && b->acc[2] <= 0.0) { /* on the floor: resting, level */
            b->pos[2] = 0.0;
            for (int a = 0; a < 3; a++) {
                b->vel[a] = 0.0;
                b->acc[a] = 0.0;
                b->omega[a] = 0.0;
            }
            b->quat[0] = 1.0;
            b->quat[1] = b->quat[2] = b->quat[3] = 0.0;
        } else if (b->pos[2] < 0.0) { /* lifting off the floor it hit: never through it */
            b->pos[2] = 0.0;
            b->vel[2] = b->vel[2] > 0.0 ? b->vel[2] : 0.0;
        }
    }
}

typedef struct {
    double memory, kick_force, kick_torque;
} wobble_step_t;

static void tick(plant_body_t *b, const plant_disturbance_t *d, const wobble_step_t *wobble,
                 const plant_body_t *batch, uint32_t n, const double *src, uint32_t ns)
{
    setpoint_t sp;
    state_t st;
    sensorData_t sens;
    controller_inputs(b, &sp, &st, &sens);
    controllerPid(&s_control, &sp, &sens, &st, b->tick);
    motors_thrust_uncapped_t uncapped;
    motors_thrust_pwm_t pwm;
    powerDistribution(&s_control, &uncapped);
    powerDistributionCap(&uncapped, &pwm);
    /* Gauss-Markov wobble: memory over one tick, innovation keeping the std stationary. */
    double force[3], torque[3];
    if (d->wobble_force_n > 0.0 || d->wobble_torque_nm > 0.0) {
        double g[6];
        gauss2(b->rng, &g[0]);
        gauss2(b->rng, &g[2]);
        gauss2(b->rng, &g[4]);
        for (int k = 0; k < 3; k++) {
            b->wobble[k] = wobble->memory * b->wobble[k] + wobble->kick_force * g[k];
            b->wobble[3 + k] = wobble->memory * b->wobble[3 + k] + wobble->kick_torque * g[3 + k];
        }
    }
    for (int k = 0; k < 3; k++) {
        force[k] = b->wobble[k];
        torque[k] = b->wobble[3 + k];
    }
    for (uint32_t j = 0; j < n; j++) {
        if (&batch[j] != b) {
            force[2] -= wash(b->pos, batch[j].pos, d);
        }
    }
    for (uint32_t j = 0; j < ns; j++) {
        force[2] -= wash(b->pos, &src[3 * j], d);
    }
    physics(b, pwm.list, force, torque);
    b->tick++;
}

void plant_step(plant_body_t *bodies, uint32_t n, uint32_t ticks, const plant_disturbance_t *dist,
                const int32_t *modes, const double *setpoints, const double *est_errors,
                const double *src, uint32_t ns, double *trace, double *out)
{
    if (modes != NULL && setpoints != NULL) {
        plant_set(bodies, n, modes, setpoints);
    }
    if (est_errors != NULL) {
        for (uint32_t i = 0; i < n; i++) {
            memcpy(bodies[i].est_error, &est_errors[6 * i], sizeof bodies[i].est_error);
        }
    }
    const double memory = dist->wobble_tau_s > 0.0 ? exp(-1.0 / (PLANT_TICK_HZ * dist->wobble_tau_s)) : 0.0;
    const double kick = sqrt(1.0 - memory * memory);
    const wobble_step_t wobble = {memory, kick * dist->wobble_force_n, kick * dist->wobble_torque_nm};
    /* Tick-major so every body's wash sees the others at the same tick; each body's controller
     * state is swapped in for its tick and out after it. */
    for (uint32_t k = 0; k < ticks; k++) {
        for (uint32_t i = 0; i < n; i++) {
            ctl_load(bodies[i].ctl);
            tick(&bodies[i], dist, &wobble, bodies, n, src, ns);
            ctl_save(bodies[i].ctl);
        }
        if (trace != NULL) {
            plant_get(bodies, n, &trace[(size_t)k * n * 16u]);
        }
    }
    if (out != NULL) {
        plant_get(bodies, n, out);
    }
}

void plant_get(const plant_body_t *bodies, uint32_t n, double *out)
{
    for (uint32_t i = 0; i < n; i++) {
        const plant_body_t *b = &bodies[i];
        double *o = &out[16 * i];
        memcpy(o, b->pos, sizeof b->pos);
        memcpy(o + 3, b->vel, sizeof b->vel);
        memcpy(o + 6, b->acc, sizeof b->acc);
        memcpy(o + 9, b->quat, sizeof b->quat);
        memcpy(o + 13, b->omega, sizeof b->omega);
    }
}

void plant_set(plant_body_t *bodies, uint32_t n, const int32_t *modes, const double *setpoints)
{
    for (uint32_t i = 0; i < n; i++) {
        bodies[i].mode = modes[i];
        memcpy(bodies[i].setpoint, &setpoints[3 * i], sizeof bodies[i].setpoint);
    }
}

uint32_t plant_body_size(void) { return (uint32_t)sizeof(plant_body_t); }
