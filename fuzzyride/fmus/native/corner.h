/* The corner of the paper's quarter car as plain C: spring, damper, hydraulic actuator,
 * bump stop, tire; RK4 with the stiff-valve scheme. A line-for-line port of
 * fuzzyride/fmus/quarter_car.py (and parameters.bump_road, fmi_support.stop_step_hint),
 * which stays the reference: the same operations in the same order, so that a build
 * without floating-point contraction gives the Python model's numbers bit for bit.
 * No FMI in it, no allocation, no global state. C99. */
#ifndef FUZZYRIDE_CORNER_H
#define FUZZYRIDE_CORNER_H

/* Hidden in an FMU's binary (even where its sources are compiled with the default
 * visibility): two FMUs of different builds in one process's global scope never lend
 * each other their physics. The function-level tests' library exports them. */
#if defined(__GNUC__) && !defined(FR_EXPORT_PHYSICS)
#pragma GCC visibility push(hidden)
#endif

#include <stdbool.h>

#define FR_GRAVITY 9.81
/* quarter_car.STIFF_LIMIT, fmi_support.CONTACT_SUBSTEPS */
#define FR_STIFF_LIMIT 2.0
#define FR_CONTACT_SUBSTEPS 32

/* PlantParameters, in its field order */
typedef struct {
    double Mb, Mw, Ka, Ca, Kt, z1_max, alpha, beta, gamma, Ps, A_p, stop_stiffness,
        stop_damping;
} fr_plant_params;

/* quarter_car.PlantConstants */
typedef struct {
    double Ka, Ca, Kt, inv_Mb, inv_Mw, zmax, ks, cs, alpha_Ap2, beta, gamma_Ap, Ps, inv_Ap,
        static_load, ft_min, A_p, F_supply, stiff_rate;
    bool passive;
} fr_plant_constants;

/* (amplitude [m], start [s], duration [s]) of the built-in (1 - cos) bump */
typedef struct { double a, t0, T; } fr_bump;

/* the corner's five states z1, z2, z3, z4, F */
typedef struct { double v[5]; } fr_corner_state;

/* Which of fr_plant_params' fields, in order, must be > 0 (1) or >= 0 (0): the slaves'
 * plant check (parameters.plant_parameter_refusal); without Mb: FR_PLANT_SIGN + 1. */
extern const int FR_PLANT_SIGN[13];
/* p with Mb and the corner's twelve values from Mw on, in fr_plant_params' order */
void fr_plant_params_read(fr_plant_params *p, double Mb, const double corner[12]);
void fr_plant_constants_init(fr_plant_constants *c, const fr_plant_params *p, bool passive,
                             bool lift_off);
double fr_bump_road(double t, double amplitude, double start, double duration);
double fr_stop_force(double z1, double z2, double zmax, double ks, double cs);
double fr_valve_flow(double F, double u, double Ps, double inv_Ap);
double fr_tire_force(double z3, double r, const fr_plant_constants *c);
double fr_body_acceleration(double z1, double z2, double F, const fr_plant_constants *c,
                            double fs);
void fr_derivatives(double z1, double z2, double z3, double z4, double F, double u,
                    double r, const fr_plant_constants *c, double out[5]);
/* stage_forces: NULL, or (Fm, Fe) as quarter_car.rk4_step's */
fr_corner_state fr_rk4_step(const fr_corner_state *x, double t, double h, double u,
                            double road_extra, const fr_bump *bump,
                            const fr_plant_constants *c, const double *stage_forces);
double fr_force_stiffness(double F, double u, const fr_plant_constants *c);
double fr_implicit_force(double F0, double z2, double u, double h,
                         const fr_plant_constants *c);
void fr_transient_moments(double s0, double *I0, double *I1);
fr_corner_state fr_stiff_step(const fr_corner_state *x, double t, double h, double u,
                              double road_extra, const fr_bump *bump,
                              const fr_plant_constants *c);
fr_corner_state fr_step(const fr_corner_state *x, double t, double h, double u,
                        double road_extra, const fr_bump *bump, const fr_plant_constants *c);
int fr_substeps(double h, double max_substep);
fr_corner_state fr_integrate(const fr_corner_state *x, double t, double h, double u,
                             double road_extra, const fr_bump *bump,
                             const fr_plant_constants *c, double max_substep);
double fr_stop_step_hint(double z1, double z2, double zmax);

#if defined(__GNUC__) && !defined(FR_EXPORT_PHYSICS)
#pragma GCC visibility pop
#endif

#endif
