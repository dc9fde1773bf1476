/* The controller's law as plain C: the fuzzy memberships (fuzzyride/fmus/membership.py)
 * and the PDC with the feedback-linearising inner loop (fuzzyride/fmus/control_law.py),
 * line for line, the Python the reference (corner.h says how). No FMI, no allocation, no
 * global state. C99. */
#ifndef FUZZYRIDE_CONTROL_H
#define FUZZYRIDE_CONTROL_H

/* Hidden in an FMU's binary (even where its sources are compiled with the default
 * visibility): two FMUs of different builds in one process's global scope never lend
 * each other their physics. The function-level tests' library exports them. */
#if defined(__GNUC__) && !defined(FR_EXPORT_PHYSICS)
#pragma GCC visibility push(hidden)
#endif

#include <stdbool.h>
#include <stddef.h>

/* parameters.MAX_RULES */
#define FR_MAX_RULES 8
/* control_law.TRACKING_STEP, SATURATION_MARGIN, PUMPED_STEP */
#define FR_TRACKING_STEP 1.0
#define FR_SATURATION_MARGIN 0.9
#define FR_PUMPED_STEP 0.2

double fr_smoothstep7(double h, double q, double s);
/* mu_1..mu_m (m = n_transitions + 1) into mu */
void fr_memberships(double h, const double *c, const double *d, int n_transitions,
                    double *mu);
/* eta_i = mu_i / fsum(mu) (math.fsum: the correctly rounded sum) */
void fr_normalized_memberships(double h, const double *c, const double *d,
                               int n_transitions, double *eta);
/* math.fsum of n finite values */
double fr_fsum(const double *v, int n);
/* 0 if 0 <= c1 < d1 <= c2 < ... <= z1_max, else writes why into msg and returns 1 */
int fr_check_abscissas(const double *c, const double *d, int n, double z1_max, char *msg,
                       size_t size);

double fr_sat(double x, double limit);
double fr_zc_rate(double zc, double F, double F1, double lam_c, double k_c);
/* has_valve: F_valve given (else the valve's pressure drop is taken at F) */
double fr_inner_loop_input(double z2, double F, double F_cmd, double dF_cmd, double zc,
                           double dzc, double lam_t, double F1, double alpha_Ap2,
                           double beta, double gamma_Ap, double Ps, double inv_Ap,
                           bool has_valve, double F_valve);

/* control_law.ControllerConfig */
typedef struct {
    int m;
    double K[FR_MAX_RULES][4];
    double c[FR_MAX_RULES - 1], d[FR_MAX_RULES - 1];
    double lam_t, lam_c, k_c, F1;
    double alpha, beta, gamma, Ps, A_p;
    double envelope_tau;
    int fcmd_derivative, hold_compensation;
} fr_controller_config;

/* control_law.ControllerCore: constants, state and the last evaluation */
typedef struct {
    int m;
    double K[FR_MAX_RULES][4];
    double c[FR_MAX_RULES - 1], d[FR_MAX_RULES - 1];
    double first_c, last_d;
    double lam_t, lam_c, k_c, F1, alpha_Ap2, beta, gamma_Ap, Ps, inv_Ap, envelope_tau;
    int fcmd_derivative, hold_compensation;
    /* state (has_*: the Python's "is not None") */
    double zc, prev_F_cmd, prev_z2, prev_F, last_step, envelope;
    bool has_prev_F_cmd, has_prev_z2;
    /* last evaluation */
    double h, eta[FR_MAX_RULES], F_cmd, dF_cmd, u, F_, z2_;
    /* the step hint */
    double saturating, supply, tracking_hint, saturation_hint, pumped_hint, step_limit;
} fr_controller;

void fr_controller_init(fr_controller *core, const fr_controller_config *cfg);
double fr_controller_schedule(const fr_controller *core, double z1);
double fr_controller_evaluate(fr_controller *core, double z1, double z2, double z3,
                              double z4, double F);
void fr_controller_advance(fr_controller *core, double step);

#if defined(__GNUC__) && !defined(FR_EXPORT_PHYSICS)
#pragma GCC visibility pop
#endif

#endif
