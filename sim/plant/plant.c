/* SPDX-License-Identifier: MIT */
/*
 * plant.c - DC-motor + body plant, paper eqs. (1)-(7) with the corrected mass
 * matrix (design NOTES.md section 2). See plant.h for the model and the
 * integration scheme.
 */
#include "plant.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* C99 has no M_PI. */
#define PLANT_PI 3.14159265358979323846
#define PLANT_TWO_PI (2.0 * PLANT_PI)

#define FIELD(f) offsetof(plant_params_t, f)

const plant_param_info_t plant_param_info[] = {
    {"mass_kg", "kg", 0, FIELD(mass_kg)},
    {"body_inertia_kgm2", "kg m^2", 0, FIELD(body_inertia_kgm2)},
    {"wheel_radius_m", "m", 0, FIELD(wheel_radius_m)},
    {"wheel_base_m", "m", 0, FIELD(wheel_base_m)},
    {"wheel_inertia_kgm2", "kg m^2", 0, FIELD(wheel_inertia_kgm2)},
    {"back_emf_v_s_per_rad", "V s/rad", 0, FIELD(back_emf_v_s_per_rad)},
    {"torque_constant_nm_per_a", "N m/A", 0, FIELD(torque_constant_nm_per_a)},
    {"motor_resistance_ohm", "ohm", 0, FIELD(motor_resistance_ohm)},
    {"gear_ratio", "motor turns per wheel turn", 0, FIELD(gear_ratio)},
    {"supply_voltage_v", "V", 0, FIELD(supply_voltage_v)},
    {"encoder_counts_per_wheel_rev", "counts per wheel turn (integer)", 1,
     FIELD(encoder_counts_per_wheel_rev)},
    {"rk4_substeps_per_ms", "RK4 steps per 1 ms tick (integer)", 1, FIELD(rk4_substeps_per_ms)},
};
const size_t plant_param_count = sizeof plant_param_info / sizeof plant_param_info[0];

int plant_params_set(plant_params_t *params, const char *key, double value,
                     int is_integer_literal, char *err, size_t err_len)
{
    size_t i;
    for (i = 0; i < plant_param_count; ++i) {
        const plant_param_info_t *info = &plant_param_info[i];
        unsigned char *base = (unsigned char *)params;
        if (strcmp(key, info->key) != 0) {
            continue;
        }
        if (info->is_integer) {
            uint32_t v;
            if (!is_integer_literal || value < 1.0 || value > 4294967295.0) {
                snprintf(err, err_len, "%s must be an integer 1..4294967295 (%s), got %.17g",
                         key, info->unit, value);
                return -2;
            }
            v = (uint32_t)value;
            if (strcmp(key, "rk4_substeps_per_ms") == 0 && v > 1000u) {
                snprintf(err, err_len, "rk4_substeps_per_ms must be an integer 1..1000, got %lu",
                         (unsigned long)v);
                return -2;
            }
            memcpy(base + info->offset, &v, sizeof v);
        } else {
            /* Every physical parameter is positive; J may be 0 (massless
             * wheels: the mass matrix stays invertible while M, I > 0). */
            const int zero_ok = strcmp(key, "wheel_inertia_kgm2") == 0;
            if (!isfinite(value) || value < 0.0 || (value == 0.0 && !zero_ok)) {
                snprintf(err, err_len, "%s must be a number %s [%s], got %.17g", key,
                         zero_ok ? ">= 0" : "> 0", info->unit, value);
                return -2;
            }
            memcpy(base + info->offset, &value, sizeof value);
        }
        return 0;
    }
    snprintf(err, err_len, "unknown plant key '%s'", key);
    return -1;
}

int plant_params_check(const plant_params_t *p, char *err, size_t err_len)
{
    struct {
        const char *key;
        double value;
        int zero_ok;
    } positive[] = {
        {"mass_kg", p->mass_kg, 0},
        {"body_inertia_kgm2", p->body_inertia_kgm2, 0},
        {"wheel_radius_m", p->wheel_radius_m, 0},
        {"wheel_base_m", p->wheel_base_m, 0},
        {"wheel_inertia_kgm2", p->wheel_inertia_kgm2, 1},
        {"back_emf_v_s_per_rad", p->back_emf_v_s_per_rad, 0},
        {"torque_constant_nm_per_a", p->torque_constant_nm_per_a, 0},
        {"motor_resistance_ohm", p->motor_resistance_ohm, 0},
        {"gear_ratio", p->gear_ratio, 0},
        {"supply_voltage_v", p->supply_voltage_v, 0},
    };
    size_t i;
    for (i = 0; i < sizeof positive / sizeof positive[0]; ++i) {
        double v = positive[i].value;
        if (!isfinite(v) || v < 0.0 || (v == 0.0 && !positive[i].zero_ok)) {
            snprintf(err, err_len, "%s must be %s, got %.17g", positive[i].key,
                     positive[i].zero_ok ? ">= 0" : "> 0", v);
            return -1;
        }
    }
    if (p->encoder_counts_per_wheel_rev < 1u) {
        snprintf(err, err_len, "encoder_counts_per_wheel_rev must be >= 1");
        return -1;
    }
    if (p->rk4_substeps_per_ms < 1u || p->rk4_substeps_per_ms > 1000u) {
        snprintf(err, err_len, "rk4_substeps_per_ms must be 1..1000, got %lu",
                 (unsigned long)p->rk4_substeps_per_ms);
        return -1;
    }
    return 0;
}

void plant_mass_matrix(const plant_params_t *p, double out[2][2])
{
    /* Eq. (3) corrected: I r^2 / L^2, not I r^2 / L; symmetric (NOTES.md 2). */
    const double r2 = p->wheel_radius_m * p->wheel_radius_m;
    const double m_term = p->mass_kg * r2 / 4.0;
    const double i_term = p->body_inertia_kgm2 * r2 / (p->wheel_base_m * p->wheel_base_m);
    out[0][0] = m_term + i_term + p->wheel_inertia_kgm2;
    out[0][1] = m_term - i_term;
    out[1][0] = m_term - i_term;
    out[1][1] = m_term + i_term + p->wheel_inertia_kgm2;
}

int plant_init(plant_t *plant, const plant_params_t *params, double x_m, double y_m,
               double heading_rad)
{
    char err[160];
    double det, inv[2][2], damping, gain;
    int i, j;
    if (plant_params_check(params, err, sizeof err) != 0) {
        return -1;
    }
    memset(plant, 0, sizeof *plant);
    plant->params = *params;
    plant_mass_matrix(params, plant->mass_matrix);
    /* det = (Mr^2/2 + J)(2 I r^2/L^2 + J) > 0 for the checked parameters. */
    det = plant->mass_matrix[0][0] * plant->mass_matrix[1][1] -
          plant->mass_matrix[0][1] * plant->mass_matrix[1][0];
    inv[0][0] = plant->mass_matrix[1][1] / det;
    inv[0][1] = -plant->mass_matrix[0][1] / det;
    inv[1][0] = -plant->mass_matrix[1][0] / det;
    inv[1][1] = plant->mass_matrix[0][0] / det;
    /* Eqs. (5), (6): the right-hand matrices of (3) are diagonal, so
     * A_v = inv * (-n^2 K_b K_t / R_m), B_v = inv * (n K_t / R_m). */
    damping = -params->gear_ratio * params->gear_ratio * params->back_emf_v_s_per_rad *
              params->torque_constant_nm_per_a / params->motor_resistance_ohm;
    gain = params->gear_ratio * params->torque_constant_nm_per_a / params->motor_resistance_ohm;
    for (i = 0; i < 2; ++i) {
        for (j = 0; j < 2; ++j) {
            plant->a_v[i][j] = inv[i][j] * damping;
            plant->b_v[i][j] = inv[i][j] * gain;
        }
    }
    plant->counts_per_rad = (double)params->encoder_counts_per_wheel_rev / PLANT_TWO_PI;
    plant->state.x_m = x_m;
    plant->state.y_m = y_m;
    plant->state.heading_rad = heading_rad;
    return 0;
}

void plant_set_state(plant_t *plant, const plant_state_t *state)
{
    plant->state = *state;
}

static double saturate(double u, double limit)
{
    if (isnan(u)) {
        return 0.0;
    }
    if (u > limit) {
        return limit;
    }
    if (u < -limit) {
        return -limit;
    }
    return u;
}

void plant_set_voltage(plant_t *plant, double u_r_v, double u_l_v)
{
    plant->u_r_v = saturate(u_r_v, plant->params.supply_voltage_v);
    plant->u_l_v = saturate(u_l_v, plant->params.supply_voltage_v);
}

/* State vector order: thR, thL, wR, wL, x, y, heading. */
enum { S_TH_R, S_TH_L, S_W_R, S_W_L, S_X, S_Y, S_H, S_N };

typedef struct {
    double a00, a01, a10, a11; /* A_v */
    double bu_r, bu_l;         /* B_v u, constant over the hold interval */
    double half_r, r_over_l;   /* eqs. (1)-(2) with v_R = r thR', v_L = r thL' */
} deriv_coef_t;

static void deriv(const deriv_coef_t *c, const double s[S_N], double ds[S_N])
{
    const double wr = s[S_W_R];
    const double wl = s[S_W_L];
    const double v = c->half_r * (wr + wl);  /* eq. (1) */
    ds[S_TH_R] = wr;
    ds[S_TH_L] = wl;
    ds[S_W_R] = c->a00 * wr + c->a01 * wl + c->bu_r; /* eq. (4) */
    ds[S_W_L] = c->a10 * wr + c->a11 * wl + c->bu_l;
    ds[S_X] = v * cos(s[S_H]);
    ds[S_Y] = v * sin(s[S_H]);
    ds[S_H] = c->r_over_l * (wr - wl);       /* eq. (2) */
}

void plant_advance(plant_t *plant, double dt_s, uint32_t substeps)
{
    deriv_coef_t c;
    double s[S_N], k1[S_N], k2[S_N], k3[S_N], k4[S_N], tmp[S_N];
    double h;
    uint32_t n;
    int i;
    if (substeps == 0u || !(dt_s > 0.0)) {
        return;
    }
    h = dt_s / (double)substeps;
    c.a00 = plant->a_v[0][0];
    c.a01 = plant->a_v[0][1];
    c.a10 = plant->a_v[1][0];
    c.a11 = plant->a_v[1][1];
    c.bu_r = plant->b_v[0][0] * plant->u_r_v + plant->b_v[0][1] * plant->u_l_v;
    c.bu_l = plant->b_v[1][0] * plant->u_r_v + plant->b_v[1][1] * plant->u_l_v;
    c.half_r = plant->params.wheel_radius_m / 2.0;
    c.r_over_l = plant->params.wheel_radius_m / plant->params.wheel_base_m;

    s[S_TH_R] = plant->state.theta_r_rad;
    s[S_TH_L] = plant->state.theta_l_rad;
    s[S_W_R] = plant->state.omega_r_radps;
    s[S_W_L] = plant->state.omega_l_radps;
    s[S_X] = plant->state.x_m;
    s[S_Y] = plant->state.y_m;
    s[S_H] = plant->state.heading_rad;

    /* Classic RK4; the input is piecewise constant and every substep lies
     * inside one hold interval, so the right-hand side is smooth on each. */
    for (n = 0; n < substeps; ++n) {
        deriv(&c, s, k1);
        for (i = 0; i < S_N; ++i) tmp[i] = s[i] + 0.5 * h * k1[i];
        deriv(&c, tmp, k2);
        for (i = 0; i < S_N; ++i) tmp[i] = s[i] + 0.5 * h * k2[i];
        deriv(&c, tmp, k3);
        for (i = 0; i < S_N; ++i) tmp[i] = s[i] + h * k3[i];
        deriv(&c, tmp, k4);
        for (i = 0; i < S_N; ++i) {
            s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }

    plant->state.theta_r_rad = s[S_TH_R];
    plant->state.theta_l_rad = s[S_TH_L];
    plant->state.omega_r_radps = s[S_W_R];
    plant->state.omega_l_radps = s[S_W_L];
    plant->state.x_m = s[S_X];
    plant->state.y_m = s[S_Y];
    plant->state.heading_rad = s[S_H];
    plant->time_s += dt_s;
}

void plant_step_1ms(plant_t *plant)
{
    plant_advance(plant, 1e-3, plant->params.rk4_substeps_per_ms);
}

uint32_t plant_encoder_count_of_angle(double counts_per_rad, double theta_rad)
{
    /* floor, not round: a real quadrature decoder reports the last edge
     * passed. The int64 -> uint64 -> uint32 chain is the modulo-2^32 wrap of
     * a free-running hardware counter (well defined in C for unsigned). */
    double c = floor(theta_rad * counts_per_rad);
    int64_t ci;
    if (c > 9.0e18) {
        c = 9.0e18;
    } else if (c < -9.0e18 || isnan(c)) {
        c = isnan(c) ? 0.0 : -9.0e18;
    }
    ci = (int64_t)c;
    return (uint32_t)((uint64_t)ci & 0xFFFFFFFFu);
}

void plant_encoder_counts(const plant_t *plant, uint32_t *count_r, uint32_t *count_l)
{
    *count_r = plant_encoder_count_of_angle(plant->counts_per_rad, plant->state.theta_r_rad);
    *count_l = plant_encoder_count_of_angle(plant->counts_per_rad, plant->state.theta_l_rad);
}

double plant_v_mps(const plant_t *plant)
{
    return plant->params.wheel_radius_m *
           (plant->state.omega_r_radps + plant->state.omega_l_radps) / 2.0;
}

double plant_omega_radps(const plant_t *plant)
{
    return plant->params.wheel_radius_m *
           (plant->state.omega_r_radps - plant->state.omega_l_radps) /
           plant->params.wheel_base_m;
}

double plant_wrap_angle(double a)
{
    /* (-pi, pi]: a - 2 pi ceil((a - pi) / 2 pi). */
    return a - PLANT_TWO_PI * ceil((a - PLANT_PI) / PLANT_TWO_PI);
}
