/* SPDX-License-Identifier: MIT */
/*
 * plant.h - DC-motor + body plant of the two-wheel differential robot, paper
 * eqs. (1)-(7), for the SIL (sim/ only: doubles are fine here, never in
 * firmware/core).
 *
 * State: wheel angles theta_R, theta_L [rad] (unwrapped, positive = wheel
 * turning forward), their rates [rad/s], and the body pose x, y [m],
 * heading [rad] (unwrapped, counter-clockwise).
 *
 * Wheel dynamics, eq. (3) with the slips of the paper corrected (design
 * NOTES.md section 2):
 *
 *   Mm [thR'' thL'']^T = -(n^2 K_b K_t / R_m) [thR' thL']^T + (n K_t / R_m) [u_R u_L]^T
 *
 *   Mm = [ Mr^2/4 + I r^2/L^2 + J    Mr^2/4 - I r^2/L^2     ]
 *        [ Mr^2/4 - I r^2/L^2        Mr^2/4 + I r^2/L^2 + J ]
 *
 * (the paper prints I r^2/L, dimensionally wrong, and Mr^2/2 in one entry of
 * eq. (5); the matrix above is the Hessian of the kinetic energy
 * T = M v^2/2 + I w^2/2 + J (thR'^2 + thL'^2)/2, see tests/c/sim/test_plant.c).
 * K_b is in V s/rad (the paper says kg m^2). A_v = Mm^-1 diag(-n^2 K_b K_t/R_m)
 * (eq. 5), B_v = Mm^-1 diag(n K_t/R_m) (eq. 6).
 *
 * Body kinematics, eqs. (1), (2), (7): v = r (thR' + thL')/2,
 * omega = r (thR' - thL')/L, x' = v cos(heading), y' = v sin(heading),
 * heading' = omega.
 *
 * Integration: classic RK4 on the whole 7-state with the motor voltages held
 * constant over each call (zero-order hold: the firmware writes the H-bridge
 * once per 1 ms tick). plant_step_1ms() takes rk4_substeps_per_ms equal
 * substeps (the plant file says how many: 2 -> h = 0.5 ms, against time
 * constants of 78/84 ms). The step-halving test (tests/c/sim/test_plant.c)
 * shows a Figure 5 sized path changes by about 1e-13 m (requirement: < 1 mm).
 */
#ifndef SWIPENAV_SIM_PLANT_H
#define SWIPENAV_SIM_PLANT_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    double mass_kg;                   /* M, body mass [kg] */
    double body_inertia_kgm2;         /* I, body yaw inertia [kg m^2] */
    double wheel_radius_m;            /* r [m] */
    double wheel_base_m;              /* L, distance between the wheels [m] */
    double wheel_inertia_kgm2;        /* J, wheel + reflected motor inertia, per wheel, at the wheel [kg m^2] */
    double back_emf_v_s_per_rad;      /* K_b, at the motor shaft [V s/rad] */
    double torque_constant_nm_per_a;  /* K_t, at the motor shaft [N m/A] */
    double motor_resistance_ohm;      /* R_m [ohm] */
    double gear_ratio;                /* n, motor turns per wheel turn */
    double supply_voltage_v;          /* H-bridge saturation: |u| <= supply [V] */
    uint32_t encoder_counts_per_wheel_rev; /* quadrature counts per wheel turn */
    uint32_t rk4_substeps_per_ms;     /* RK4 steps per 1 ms tick (h = 1 ms / this) */
} plant_params_t;

typedef struct {
    double theta_r_rad, theta_l_rad;     /* wheel angles, unwrapped */
    double omega_r_radps, omega_l_radps; /* wheel rates */
    double x_m, y_m, heading_rad;        /* body pose, heading unwrapped */
} plant_state_t;

typedef struct {
    plant_params_t params;
    double mass_matrix[2][2];  /* Mm above [kg m^2] */
    double a_v[2][2];          /* eq. (5) [1/s] */
    double b_v[2][2];          /* eq. (6) [rad/(s^2 V)] */
    double counts_per_rad;     /* encoder_counts_per_wheel_rev / 2 pi */
    plant_state_t state;
    double u_r_v, u_l_v;       /* applied (saturated) voltages, held */
    double time_s;             /* integrated time since plant_init */
} plant_t;

/* Name, unit and source of every key of the plant file, for errors and docs. */
typedef struct {
    const char *key;
    const char *unit;
    int is_integer;            /* 1: the value must be an integer literal (uint32_t field) */
    size_t offset;             /* offsetof(plant_params_t, field) */
} plant_param_info_t;

extern const plant_param_info_t plant_param_info[];
extern const size_t plant_param_count;

/* Set one parameter by its plant-file key. Returns 0, -1 for an unknown key,
 * -2 for a value of the wrong kind (err says why). No range check here:
 * plant_params_check() runs once every key is set. */
int plant_params_set(plant_params_t *params, const char *key, double value,
                     int is_integer_literal, char *err, size_t err_len);
/* Physical plausibility (positive masses, ...). 0 or -1 with err filled. */
int plant_params_check(const plant_params_t *params, char *err, size_t err_len);

/* Mass matrix of eq. (3), corrected (see above). */
void plant_mass_matrix(const plant_params_t *params, double out[2][2]);

/* 0, or -1 if plant_params_check() fails. Wheels at rest at angle 0, pose
 * (x, y, heading), voltages 0. */
int plant_init(plant_t *plant, const plant_params_t *params, double x_m,
               double y_m, double heading_rad);

/* Replace the state (tests: start at a steady speed, near an encoder wrap). */
void plant_set_state(plant_t *plant, const plant_state_t *state);

/* H-bridge: clamps each voltage to +-supply_voltage_v; held until the next call. */
void plant_set_voltage(plant_t *plant, double u_r_v, double u_l_v);

/* Integrate dt_s with `substeps` equal RK4 steps, voltages held. */
void plant_advance(plant_t *plant, double dt_s, uint32_t substeps);
/* One 1 ms tick: plant_advance(plant, 1e-3, rk4_substeps_per_ms). */
void plant_step_1ms(plant_t *plant);

/* Quadrature counts: floor(theta * counts_per_rev / 2 pi), wrapping mod 2^32. */
void plant_encoder_counts(const plant_t *plant, uint32_t *count_r, uint32_t *count_l);
uint32_t plant_encoder_count_of_angle(double counts_per_rad, double theta_rad);

/* Eqs. (1)-(2) from the wheel rates. */
double plant_v_mps(const plant_t *plant);
double plant_omega_radps(const plant_t *plant);

/* Angle wrapped to (-pi, pi]. */
double plant_wrap_angle(double a);

#endif
