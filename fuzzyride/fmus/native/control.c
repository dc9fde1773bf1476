/* The controller's law: fuzzyride/fmus/membership.py and control_law.py in C (control.h). */
#include "control.h"

#include <math.h>
#include <stdio.h>

#include "corner.h"

double fr_smoothstep7(double h, double q, double s)
{
    double x, x4, p;
    if (h <= q)
        return 0.0;
    if (h >= s)
        return 1.0;
    x = (h - q) / (s - q);
    x4 = x * x * x * x;
    p = x4 * (35.0 + x * (-84.0 + x * (70.0 - 20.0 * x)));
    return p < 1.0 ? p : 1.0;
}

void fr_memberships(double h, const double *c, const double *d, int n, double *mu)
{
    double rises[FR_MAX_RULES - 1] = {0.0};
    int i;
    if (n <= 0) {
        mu[0] = 1.0;
        return;
    }
    for (i = 0; i < n; i++)
        rises[i] = fr_smoothstep7(h, c[i], d[i]);
    mu[0] = 1.0 - rises[0];
    for (i = 1; i < n; i++)
        mu[i] = rises[i - 1] * (1.0 - rises[i]);
    mu[n] = rises[n - 1];
}

double fr_fsum(const double *v, int count)
{
    /* CPython's math.fsum (Shewchuk's exact partials, half-even rounding at the end) */
    double p[2 * FR_MAX_RULES + 2], x, y, t, hi, yr, lo = 0.0;
    int n = 0, i, j, k;
    for (k = 0; k < count; k++) {
        x = v[k];
        for (i = j = 0; j < n; j++) {
            y = p[j];
            if (fabs(x) < fabs(y)) {
                t = x;
                x = y;
                y = t;
            }
            hi = x + y;
            yr = hi - x;
            lo = y - yr;
            if (lo != 0.0)
                p[i++] = lo;
            x = hi;
        }
        n = i;
        if (x != 0.0)
            p[n++] = x;
    }
    hi = 0.0;
    if (n > 0) {
        hi = p[--n];
        while (n > 0) {
            x = hi;
            y = p[--n];
            hi = x + y;
            yr = hi - x;
            lo = y - yr;
            if (lo != 0.0)
                break;
        }
        if (n > 0 && ((lo < 0.0 && p[n - 1] < 0.0) || (lo > 0.0 && p[n - 1] > 0.0))) {
            y = lo * 2.0;
            x = hi + y;
            yr = x - hi;
            if (y == yr)
                hi = x;
        }
    }
    return hi;
}

void fr_normalized_memberships(double h, const double *c, const double *d, int n,
                               double *eta)
{
    double total;
    int i;
    fr_memberships(h, c, d, n, eta);
    total = fr_fsum(eta, n + 1);
    for (i = 0; i <= n; i++)
        eta[i] = eta[i] / total;
}

int fr_check_abscissas(const double *c, const double *d, int n, double z1_max, char *msg,
                       size_t size)
{
    double prev = 0.0;
    int i;
    for (i = 0; i < n; i++) {
        if (!(isfinite(c[i]) && isfinite(d[i]))) {
            snprintf(msg, size, "c%d = %.17g m, d%d = %.17g m must be finite", i + 1, c[i],
                     i + 1, d[i]);
            return 1;
        }
        if (c[i] < prev) {
            if (i == 0)
                snprintf(msg, size, "c1 = %.6g m must be >= 0", c[i]);
            else
                snprintf(msg, size, "c%d = %.6g m must be >= d%d = %.6g m", i + 1, c[i], i,
                         prev);
            return 1;
        }
        if (!(c[i] < d[i])) {
            snprintf(msg, size, "c%d = %.6g m must be < d%d = %.6g m", i + 1, c[i], i + 1,
                     d[i]);
            return 1;
        }
        prev = d[i];
    }
    if (n > 0 && prev > z1_max) {
        snprintf(msg, size, "d%d = %.6g m must be <= z1_max = %.6g m", n, prev, z1_max);
        return 1;
    }
    return 0;
}

double fr_sat(double x, double limit)
{
    if (x > limit)
        return limit;
    if (x < -limit)
        return -limit;
    return x;
}

double fr_zc_rate(double zc, double F, double F1, double lam_c, double k_c)
{
    return -lam_c * zc - k_c * lam_c * (F - fr_sat(F, F1));
}

double fr_inner_loop_input(double z2, double F, double F_cmd, double dF_cmd, double zc,
                           double dzc, double lam_t, double F1, double alpha_Ap2,
                           double beta, double gamma_Ap, double Ps, double inv_Ap,
                           bool has_valve, double F_valve)
{
    double sF = fr_sat(F, F1);
    double nu = alpha_Ap2 * z2 + (beta - lam_t) * sF + lam_t * (F_cmd + zc) + dF_cmd + dzc;
    double sV = has_valve ? fr_sat(F_valve, F1) : sF;
    double dp;
    if (nu > 0.0)
        dp = Ps - sV * inv_Ap;
    else if (nu < 0.0)
        dp = Ps + sV * inv_Ap;
    else
        return 0.0;
    return nu / (gamma_Ap * sqrt(dp));
}

void fr_controller_init(fr_controller *core, const fr_controller_config *cfg)
{
    int i, j, m = cfg->m;
    core->m = m;
    for (i = 0; i < m; i++)
        for (j = 0; j < 4; j++)
            core->K[i][j] = cfg->K[i][j];
    for (i = 0; i < m - 1; i++) {
        core->c[i] = cfg->c[i];
        core->d[i] = cfg->d[i];
    }
    core->first_c = m > 1 ? cfg->c[0] : INFINITY;
    core->last_d = m > 1 ? cfg->d[m - 2] : INFINITY;
    core->lam_t = cfg->lam_t;
    core->lam_c = cfg->lam_c;
    core->k_c = cfg->k_c;
    core->F1 = cfg->F1;
    core->alpha_Ap2 = cfg->alpha * cfg->A_p * cfg->A_p;
    core->beta = cfg->beta;
    core->gamma_Ap = cfg->gamma * cfg->A_p;
    core->Ps = cfg->Ps;
    core->inv_Ap = 1.0 / cfg->A_p;
    core->envelope_tau = cfg->envelope_tau;
    core->fcmd_derivative = cfg->fcmd_derivative;
    core->hold_compensation = cfg->hold_compensation;
    core->zc = 0.0;
    core->prev_F_cmd = 0.0;
    core->has_prev_F_cmd = false;
    core->prev_z2 = 0.0;
    core->has_prev_z2 = false;
    core->prev_F = 0.0;
    core->last_step = 0.0;
    core->envelope = 0.0;
    core->h = 0.0;
    for (i = 0; i < FR_MAX_RULES; i++)
        core->eta[i] = 0.0;
    core->F_cmd = core->dF_cmd = core->u = core->F_ = core->z2_ = 0.0;
    core->saturating = FR_SATURATION_MARGIN * core->F1;
    core->supply = cfg->Ps * cfg->A_p;
    core->tracking_hint = FR_TRACKING_STEP / core->lam_t;
    core->saturation_hint = 1.0 / (core->k_c * core->lam_c);
    core->pumped_hint = FR_PUMPED_STEP / (core->k_c * core->lam_c);
    core->step_limit = core->tracking_hint;
}

double fr_controller_schedule(const fr_controller *core, double z1)
{
    double a = fabs(z1), held;
    if (core->envelope_tau > 0.0 && core->last_step > 0.0) {
        held = core->envelope * exp(-core->last_step / core->envelope_tau);
        return a > held ? a : held;
    }
    return a;
}

double fr_controller_evaluate(fr_controller *core, double z1, double z2, double z3,
                              double z4, double F)
{
    double h = fr_controller_schedule(core, z1);
    double eta[FR_MAX_RULES], F_cmd = 0.0, dF_cmd, dzc, z2_held = z2, F_valve = 0.0, u;
    double active;
    bool has_valve = false;
    int i, m = core->m;
    if (h <= core->first_c) {
        for (i = 0; i < m; i++)
            eta[i] = i == 0 ? 1.0 : 0.0;
    } else if (h >= core->last_d) {
        for (i = 0; i < m; i++)
            eta[i] = i == m - 1 ? 1.0 : 0.0;
    } else {
        fr_normalized_memberships(h, core->c, core->d, m - 1, eta);
    }
    for (i = 0; i < m; i++) {
        double w = eta[i];
        const double *k = core->K[i];
        if (w != 0.0)
            F_cmd += w * (k[0] * z1 + k[1] * z2 + k[2] * z3 + k[3] * z4);
    }
    if (core->fcmd_derivative == 0 && core->has_prev_F_cmd && core->last_step > 0.0)
        dF_cmd = (F_cmd - core->prev_F_cmd) / core->last_step;
    else
        dF_cmd = 0.0;
    dzc = fr_zc_rate(core->zc, F, core->F1, core->lam_c, core->k_c);
    if (core->hold_compensation && core->has_prev_z2) {
        z2_held = z2 + 0.5 * (z2 - core->prev_z2);
        if (core->hold_compensation == 2) {
            F_valve = F + 0.5 * (F - core->prev_F);
            has_valve = true;
        }
    }
    core->z2_ = z2;
    u = fr_inner_loop_input(z2_held, F, F_cmd, dF_cmd, core->zc, dzc, core->lam_t, core->F1,
                            core->alpha_Ap2, core->beta, core->gamma_Ap, core->Ps,
                            core->inv_Ap, has_valve, F_valve);
    core->h = h;
    for (i = 0; i < m; i++)
        core->eta[i] = eta[i];
    core->F_cmd = F_cmd;
    core->dF_cmd = dF_cmd;
    core->u = u;
    core->F_ = F;
    active = fabs(F);
    if (fabs(F_cmd) > active)
        active = fabs(F_cmd);
    core->step_limit = active >= core->saturating ? core->saturation_hint
                                                   : core->tracking_hint;
    if ((F > core->supply || F < -core->supply)
        && fabs(core->gamma_Ap * fr_valve_flow(F, u, core->Ps, core->inv_Ap) * u)
               < fabs(core->alpha_Ap2 * z2))
        core->step_limit = core->pumped_hint;
    return u;
}

void fr_controller_advance(fr_controller *core, double step)
{
    double F = core->F_;
    double target = -core->k_c * (F - fr_sat(F, core->F1));
    double decay = exp(-core->lam_c * step);
    core->zc = target + (core->zc - target) * decay;
    core->prev_F_cmd = core->F_cmd;
    core->has_prev_F_cmd = true;
    core->prev_z2 = core->z2_;
    core->has_prev_z2 = true;
    core->prev_F = F;
    core->envelope = core->h;
    core->last_step = step;
}
