/* SPDX-License-Identifier: MIT */
/*
 * trace_csv.c - the per-tick trace CSV of both SIL programs (swipenav-sil and
 * swipenav-sil-can): one header, one row format, so a live run's trace and its
 * lockstep replay compare column by column.
 */
#include "trace_csv.h"

#include <math.h>
#include <string.h>

const char sil_trace_header[] =
    "t_s,x_true_m,y_true_m,theta_true_rad,x_est_m,y_est_m,theta_est_rad,v_mps,omega_radps,"
    "wheel_r_radps,wheel_l_radps,volts_r,volts_l,w_o,w_g,state,"
    "nav_state,unreachable_reason,clearance_m,clearance_target_m\n";

int sil_trace_write_header(FILE *f)
{
    return fputs(sil_trace_header, f) < 0 ? -1 : 0;
}

/* Fixed-point decimal formatting, much faster than printf's %f (which would
 * dominate the run time): rounds |v| * 10^decimals to an integer, then writes
 * the integer part and the fraction two digits at a time. */
static const char digit_pairs[] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

static char *put_uint(char *p, unsigned long long m)
{
    char buf[24];
    char *q = buf + sizeof buf;
    while (m >= 100u) {
        unsigned d = (unsigned)(m % 100u);
        m /= 100u;
        q -= 2;
        memcpy(q, digit_pairs + 2u * d, 2);
    }
    if (m >= 10u) {
        q -= 2;
        memcpy(q, digit_pairs + 2u * (unsigned)m, 2);
    } else {
        *--q = (char)('0' + (int)m);
    }
    while (q < buf + sizeof buf) {
        *p++ = *q++;
    }
    return p;
}

/* decimals is 0, 3 or 6 */
static char *put_fixed(char *p, double v, int decimals)
{
    double s;
    unsigned long long m, ip;
    unsigned frac;
    if (!isfinite(v)) {
        memcpy(p, "nan", 3);
        return p + 3;
    }
    s = fabs(v) * (decimals == 6 ? 1e6 : decimals == 3 ? 1e3 : 1.0) + 0.5;
    if (s >= 9.0e18) {
        return p + sprintf(p, "%.*e", decimals, v);
    }
    m = (unsigned long long)s;
    if (v < 0.0 && m != 0u) {
        *p++ = '-';
    }
    if (decimals == 0) {
        return put_uint(p, m);
    }
    if (decimals == 3) {
        ip = m / 1000u;
        frac = (unsigned)(m % 1000u);
        p = put_uint(p, ip);
        *p++ = '.';
        *p++ = (char)('0' + (int)(frac / 100u));
        memcpy(p, digit_pairs + 2u * (frac % 100u), 2);
        return p + 2;
    }
    ip = m / 1000000u;
    frac = (unsigned)(m % 1000000u);
    p = put_uint(p, ip);
    *p++ = '.';
    memcpy(p, digit_pairs + 2u * (frac / 10000u), 2);
    memcpy(p + 2, digit_pairs + 2u * ((frac / 100u) % 100u), 2);
    memcpy(p + 4, digit_pairs + 2u * (frac % 100u), 2);
    return p + 6;
}

int sil_trace_write_row(FILE *f, const sil_world_t *w)
{
    sil_trace_row_t r;
    char line[512];
    char *p = line;
    sil_world_trace(w, &r);
    p = put_fixed(p, r.t_s, 3);
    *p++ = ',';
    p = put_fixed(p, r.x_true_m, 6);
    *p++ = ',';
    p = put_fixed(p, r.y_true_m, 6);
    *p++ = ',';
    p = put_fixed(p, r.theta_true_rad, 6);
    *p++ = ',';
    p = put_fixed(p, r.x_est_m, 6);
    *p++ = ',';
    p = put_fixed(p, r.y_est_m, 6);
    *p++ = ',';
    p = put_fixed(p, r.theta_est_rad, 6);
    *p++ = ',';
    p = put_fixed(p, r.v_mps, 6);
    *p++ = ',';
    p = put_fixed(p, r.omega_radps, 6);
    *p++ = ',';
    p = put_fixed(p, r.wheel_r_radps, 6);
    *p++ = ',';
    p = put_fixed(p, r.wheel_l_radps, 6);
    *p++ = ',';
    p = put_fixed(p, r.volts_r, 6);
    *p++ = ',';
    p = put_fixed(p, r.volts_l, 6);
    *p++ = ',';
    p = put_fixed(p, r.w_o, 6);
    *p++ = ',';
    p = put_fixed(p, r.w_g, 6);
    *p++ = ',';
    p = put_fixed(p, (double)r.state, 0);
    *p++ = ',';
    p = put_fixed(p, (double)r.nav_state, 0);
    *p++ = ',';
    p = put_fixed(p, (double)r.unreachable_reason, 0);
    *p++ = ',';
    p = put_fixed(p, r.clearance_m, 6);
    *p++ = ',';
    p = put_fixed(p, r.clearance_target_m, 6);
    *p++ = '\n';
    return fwrite(line, 1, (size_t)(p - line), f) == (size_t)(p - line) ? 0 : -1;
}

const char *sil_state_name(int state)
{
    switch (state) {
    case ROBOT_STATE_IDLE: return "idle";
    case ROBOT_STATE_RUNNING: return "running";
    case ROBOT_STATE_GOAL_REACHED: return "goal_reached";
    case ROBOT_STATE_STOPPED: return "stopped";
    case ROBOT_STATE_FAULT: return "fault";
    case ROBOT_STATE_UNREACHABLE: return "unreachable";
    default: return "?";
    }
}
