/* SuspensionController: the variables of fuzzyride/fmus/slaves/suspension_controller.py
 * mapped to the law (control.c), with its lazily evaluated outputs (direct feedthrough)
 * and the extrapolation of held inputs (held_inputs 0); no FMI here (fmi2_cs.h). */
#include <math.h>
#include <stdio.h>

#include "fmi2_cs.h"

static const unsigned int INPUTS[5] = {VR_z1, VR_z2, VR_z3, VR_z4, VR_F};
static const unsigned int ABSCISSAS[2][FR_MAX_RULES - 1] = {VR_C_ARRAY, VR_D_ARRAY};
static const unsigned int GAINS[FR_MAX_RULES][4] = VR_K_ARRAY;
static const unsigned int ETA[FR_MAX_RULES] = VR_ETA_ARRAY;

void fr_model_reset(fr_data *d)
{
    int k;
    d->s.dirty = true;
    for (k = 0; k < 5; k++)
        d->s.fresh[k] = true;
}

void fr_model_real_set(fr_data *d, unsigned int vr)
{
    int k;
    for (k = 0; k < 5; k++)
        if (INPUTS[k] == vr) {
            d->s.fresh[k] = true;
            d->s.dirty = true;
        }
}

/* suspension_controller._held: z1..z4 not set since the last step extrapolated from the
 * last two steps, F as held */
static void held(fr_data *d, double v[5])
{
    fr_model_state *s = &d->s;
    double r = s->steps[1] / s->steps[0];
    int k;
    s->extrapolated = true;
    for (k = 0; k < 4; k++) {
        double x = d->r[INPUTS[k]];
        v[k] = s->fresh[k] ? x : x + r * (x - s->before[k]);
    }
    v[4] = d->r[VR_F];
}

static void evaluate(fr_data *d, bool exact)
{
    fr_model_state *s = &d->s;
    double v[5];
    int k, m;
    if (!(s->dirty && s->has_core))
        return;
    for (k = 0; k < 5; k++)
        v[k] = d->r[INPUTS[k]];
    s->extrapolated = false;
    if (!(exact || (s->fresh[0] && s->fresh[1] && s->fresh[2] && s->fresh[3] && s->fresh[4])
          || d->i[VR_held_inputs] || !s->has_before))
        held(d, v);
    if (isfinite(v[0] + v[1] + v[2] + v[3] + v[4])
        || (isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]) && isfinite(v[3])
            && isfinite(v[4])))
        fr_controller_evaluate(&s->core, v[0], v[1], v[2], v[3], v[4]);
    s->dirty = false;
    d->r[VR_u] = s->core.u;
    d->r[VR_F_cmd] = s->core.F_cmd;
    d->r[VR_dF_cmd] = s->core.dF_cmd;
    d->r[VR_h] = s->core.h;
    d->r[VR_zc] = s->core.zc;
    d->r[VR_step_limit] = s->core.step_limit;
    m = s->core.m;
    for (k = 0; k < m; k++)
        d->r[ETA[k]] = s->core.eta[k];
}

void fr_model_outputs(fr_data *d)
{
    evaluate(d, false);
}

static int option(const fr_data *d, char *msg, unsigned int vr, int count)
{
    int v = d->i[vr];
    if (v >= 0 && v < count)
        return 0;
    snprintf(msg, FR_MESSAGE, "%s = %d must be one of 0 to %d", fr_variables[vr].name, v,
             count - 1);
    return 1;
}

int fr_model_exit_init(fr_data *d, char *msg)
{
    fr_controller_config cfg;
    int m = d->i[VR_n_rules], i, j;
    double c[FR_MAX_RULES - 1], dd[FR_MAX_RULES - 1];
    if (!(m >= 1 && m <= FR_MAX_RULES)) {
        snprintf(msg, FR_MESSAGE, "n_rules = %d must be between 1 and %d", m, FR_MAX_RULES);
        return 1;
    }
    if (fr_refuse_real(d, msg, VR_lam_t, 1) || fr_refuse_real(d, msg, VR_lam_c, 1)
        || fr_refuse_real(d, msg, VR_alpha, 1) || fr_refuse_real(d, msg, VR_gamma, 1)
        || fr_refuse_real(d, msg, VR_Ps, 1) || fr_refuse_real(d, msg, VR_A_p, 1)
        || fr_refuse_real(d, msg, VR_z1_max, 1) || fr_refuse_real(d, msg, VR_F1, 1)
        || fr_refuse_real(d, msg, VR_k_c, 0) || fr_refuse_real(d, msg, VR_beta, 0)
        || fr_refuse_real(d, msg, VR_envelope_tau, 0))
        return 1;
    if (!(d->r[VR_k_c] > 0.0)) {
        /* the Python controller divides by it too and refuses it (ZeroDivisionError) */
        snprintf(msg, FR_MESSAGE, "k_c = 0 must be > 0 (the anti-saturation loop's step "
                 "hint is 1 / (k_c lambda_c))");
        return 1;
    }
    if (!(d->r[VR_F1] < d->r[VR_Ps] * d->r[VR_A_p])) {
        snprintf(msg, FR_MESSAGE, "F1 = %.17g N must be < Ps*A_p = %.6g N", d->r[VR_F1],
                 d->r[VR_Ps] * d->r[VR_A_p]);
        return 1;
    }
    if (option(d, msg, VR_fcmd_derivative, 2) || option(d, msg, VR_z3_source, 2)
        || option(d, msg, VR_held_inputs, 2) || option(d, msg, VR_hold_compensation, 3))
        return 1;
    for (i = 0; i < m - 1; i++) {
        c[i] = d->r[ABSCISSAS[0][i]];
        dd[i] = d->r[ABSCISSAS[1][i]];
    }
    if (fr_check_abscissas(c, dd, m - 1, d->r[VR_z1_max], msg, FR_MESSAGE))
        return 1;
    cfg.m = m;
    for (i = 0; i < m; i++)
        for (j = 0; j < 4; j++) {
            cfg.K[i][j] = d->r[GAINS[i][j]];
            if (!isfinite(cfg.K[i][j])) {
                snprintf(msg, FR_MESSAGE, "%s = %g is not finite",
                         fr_variables[GAINS[i][j]].name, cfg.K[i][j]);
                return 1;
            }
        }
    for (i = 0; i < m - 1; i++) {
        cfg.c[i] = c[i];
        cfg.d[i] = dd[i];
    }
    for (i = 0; i < 5; i++)
        if (!isfinite(d->r[INPUTS[i]])) {
            snprintf(msg, FR_MESSAGE, "input %s = %g is not finite",
                     fr_variables[INPUTS[i]].name, d->r[INPUTS[i]]);
            return 1;
        }
    cfg.lam_t = d->r[VR_lam_t];
    cfg.lam_c = d->r[VR_lam_c];
    cfg.k_c = d->r[VR_k_c];
    cfg.F1 = d->r[VR_F1];
    cfg.alpha = d->r[VR_alpha];
    cfg.beta = d->r[VR_beta];
    cfg.gamma = d->r[VR_gamma];
    cfg.Ps = d->r[VR_Ps];
    cfg.A_p = d->r[VR_A_p];
    cfg.envelope_tau = d->r[VR_envelope_tau];
    cfg.fcmd_derivative = d->i[VR_fcmd_derivative];
    cfg.hold_compensation = d->i[VR_hold_compensation];
    fr_controller_init(&d->s.core, &cfg);
    d->s.has_core = true;
    d->s.dirty = true;
    return 0;
}

int fr_model_do_step(fr_data *d, double t, double h, char *msg)
{
    fr_model_state *s = &d->s;
    int k;
    (void)t;
    if (s->dirty || s->extrapolated) { /* the step takes the inputs it was given */
        s->dirty = true;
        evaluate(d, true);
    }
    if (!isfinite(s->core.u)) {
        snprintf(msg, FR_MESSAGE, "u = %g", s->core.u);
        return 1;
    }
    fr_controller_advance(&s->core, h);
    s->dirty = true;
    for (k = 0; k < 5; k++) {
        s->before[k] = s->stepped[k];
        s->stepped[k] = d->r[INPUTS[k]];
        s->fresh[k] = false;
    }
    s->has_before = s->has_stepped;
    s->has_stepped = true;
    s->steps[0] = s->steps[1];
    s->steps[1] = h;
    return 0;
}
