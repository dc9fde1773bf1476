/* The full car as plain C: a rigid sprung body on four of the paper's corners (heave,
 * pitch nose up, roll left side up; corners fl, fr, rl, rr), anti-roll bars, RK4 with the
 * stiff-valve scheme per corner. A line-for-line port of fuzzyride/fmus/vehicle.py, which
 * stays the reference, on corner.c (quarter_car.py): the same operations in the same
 * order, so that a build without floating-point contraction gives the Python model's
 * numbers bit for bit. No FMI in it, no allocation, no global state. C99. */
#ifndef FUZZYRIDE_VEHICLE_H
#define FUZZYRIDE_VEHICLE_H

/* Hidden in an FMU's binary (even where its sources are compiled with the default
 * visibility): two FMUs of different builds in one process's global scope never lend
 * each other their physics. The function-level tests' library exports them. */
#if defined(__GNUC__) && !defined(FR_EXPORT_PHYSICS)
#pragma GCC visibility push(hidden)
#endif

#include <stdbool.h>

#include "corner.h"

/* len(vehicle.STATE_NAMES), len(CORNER_OUTPUTS), len(BODY_OUTPUTS), len(OUTPUT_NAMES) */
#define FR_VEHICLE_N_STATES 18
#define FR_VEHICLE_N_CORNER_OUTPUTS 11
#define FR_VEHICLE_N_BODY_OUTPUTS 7
#define FR_VEHICLE_N_OUTPUTS (4 * FR_VEHICLE_N_CORNER_OUTPUTS + FR_VEHICLE_N_BODY_OUTPUTS)
/* len(vehicle.BUMP_PATTERNS): axle, left, right, diagonal (codes 0..3) */
#define FR_VEHICLE_N_BUMP_PATTERNS 4

/* vehicle.VehicleParameters, in its field order (corner.Mb unused) */
typedef struct {
    double mass, Ixx, Iyy, a, b, track_front, track_rear, seat_x, seat_y, anti_roll_front,
        anti_roll_rear;
    fr_plant_params corner;
} fr_vehicle_params;

/* vehicle.VehicleConstants (its geometry and fast tuples are corners, x, y) */
typedef struct {
    fr_plant_constants corners[4];
    double x[4], y[4];
    double inv_m, inv_Iyy, inv_Ixx;
    double arb[2];
    double seat_x, seat_y, zmax;
    bool has_bars, passive;
} fr_vehicle_constants;

/* the 18 states (vehicle.STATE_NAMES): z, z', theta, theta', phi, phi', then per corner
 * (z3, z4, F) from fr_vehicle_corner_offset(i) */
typedef struct { double v[FR_VEHICLE_N_STATES]; } fr_vehicle_state;

/* _roads_at's three tuples: each corner's road at t, t + h/2, t + h */
typedef struct { double r[3][4]; } fr_vehicle_stage_roads;

/* stage_forces of _rk4 (a NULL pointer is None): per corner has[i] false (None) or
 * f[i] = (Fm, Fe) */
typedef struct {
    bool has[4];
    double f[4][2];
} fr_vehicle_stage_forces;

/* vehicle.CORNER_OFFSET[i] */
int fr_vehicle_corner_offset(int i);
double fr_vehicle_wheelbase(const fr_vehicle_params *vp);
void fr_vehicle_positions(const fr_vehicle_params *vp, double x[4], double y[4]);
void fr_vehicle_corner_sprung_masses(const fr_vehicle_params *vp, double out[4]);
void fr_vehicle_static_tire_loads(const fr_vehicle_params *vp, double out[4]);
void fr_vehicle_constants_init(fr_vehicle_constants *vc, const fr_vehicle_params *vp,
                               bool passive, bool lift_off);
/* pattern: 0..FR_VEHICLE_N_BUMP_PATTERNS - 1 (axle, left, right, diagonal); 0, or 1 for an unknown pattern, 2 for a speed that is not
 * finite and > 0 (vehicle.corner_bumps' ValueError; out then untouched) */
int fr_vehicle_corner_bumps(double amplitude, int pattern, double speed,
                            const fr_vehicle_params *vp, double start, double duration,
                            fr_bump out[4]);
void fr_vehicle_roads_at(double t, double h, const double roads[4], const fr_bump bumps[4],
                         fr_vehicle_stage_roads *out);
void fr_vehicle_corner_roads(double t, const double roads[4], const fr_bump bumps[4],
                             double out[4]);
/* per corner (z1, z2) */
void fr_vehicle_travels(const fr_vehicle_state *x, const fr_vehicle_constants *vc,
                        double tr[4][2]);
void fr_vehicle_bar_forces(const double tr[4][2], const fr_vehicle_constants *vc,
                           double out[4]);
/* per corner (f_i, s_i); tr, bars: NULL (None) or already known */
void fr_vehicle_corner_forces(const fr_vehicle_state *x, const fr_vehicle_constants *vc,
                              const double (*tr)[2], const double *bars, double out[4][2]);
void fr_vehicle_derivatives(const fr_vehicle_state *x, const double us[4],
                            const double roads[4], const fr_vehicle_constants *vc,
                            double out[FR_VEHICLE_N_STATES]);
/* vehicle._rates: the derivatives (no bars) at x + hk k */
void fr_vehicle_rates(const fr_vehicle_state *x, const double k[FR_VEHICLE_N_STATES],
                      double hk, const double us[4], const double roads[4],
                      const fr_vehicle_constants *vc, double out[FR_VEHICLE_N_STATES]);
void fr_vehicle_derivatives_with_bars(const fr_vehicle_state *x, const double us[4],
                                      const double roads[4], const fr_vehicle_constants *vc,
                                      double out[FR_VEHICLE_N_STATES]);
/* vehicle._stage; stage_forces NULL: None */
fr_vehicle_state fr_vehicle_stage(const fr_vehicle_state *x,
                                  const double k[FR_VEHICLE_N_STATES], double h,
                                  const fr_vehicle_stage_forces *stage_forces, int which);
/* vehicle._rk4: k1_in NULL (None: computed) or given; k1_out NULL or receives k1 */
fr_vehicle_state fr_vehicle_rk4(const fr_vehicle_state *x, double h, const double us[4],
                                const fr_vehicle_stage_roads *stage_roads,
                                const fr_vehicle_constants *vc, const double *k1_in,
                                const fr_vehicle_stage_forces *stage_forces,
                                double *k1_out);
bool fr_vehicle_stiff(double F, double u, double h, const fr_plant_constants *c);
double fr_vehicle_soft_band(double u, double h, const fr_plant_constants *c);
/* has_band false: band None */
bool fr_vehicle_surely_holds(const fr_vehicle_state *x, const fr_vehicle_state *y, int i,
                             double u, bool has_band, double band,
                             const fr_vehicle_constants *vc);
bool fr_vehicle_rk4_fails(double F0, double F1, double u, double h,
                          const fr_plant_constants *c);
/* the corners stiff[0..n_stiff-1]; stage_roads, k1: NULL (None) or already known */
fr_vehicle_state fr_vehicle_stiff_step(const fr_vehicle_state *x, double t, double h,
                                       const double us[4], const double roads[4],
                                       const fr_bump bumps[4],
                                       const fr_vehicle_constants *vc, const int *stiff,
                                       int n_stiff,
                                       const fr_vehicle_stage_roads *stage_roads,
                                       const double *k1);
fr_vehicle_state fr_vehicle_step(const fr_vehicle_state *x, double t, double h,
                                 const double us[4], const double roads[4],
                                 const fr_bump bumps[4], const fr_vehicle_constants *vc);
fr_vehicle_state fr_vehicle_integrate(const fr_vehicle_state *x, double t, double h,
                                      const double us[4], const double roads[4],
                                      const fr_bump bumps[4],
                                      const fr_vehicle_constants *vc, double max_substep);
fr_vehicle_state fr_vehicle_rest_state(void);
/* per corner (z1, z2, z3, z4, F) */
void fr_vehicle_corner_states(const fr_vehicle_state *x, const fr_vehicle_constants *vc,
                              double out[4][5]);
void fr_vehicle_stop_engaged(const fr_vehicle_state *x, const fr_vehicle_constants *vc,
                             bool out[4]);
/* (z'', theta'', phi''); forces: NULL (None) or corner_forces' */
void fr_vehicle_body_accelerations(const fr_vehicle_state *x,
                                   const fr_vehicle_constants *vc,
                                   const double (*forces)[2], double out[3]);
double fr_vehicle_point_acceleration(const double acc[3], double px, double py);
double fr_vehicle_seat_acceleration(const fr_vehicle_state *x,
                                    const fr_vehicle_constants *vc);
void fr_vehicle_tire_forces(const fr_vehicle_state *x, const double road_now[4],
                            const fr_vehicle_constants *vc, double out[4]);
/* every output in vehicle.OUTPUT_NAMES order */
void fr_vehicle_measure_vector(const fr_vehicle_state *x, const double road_now[4],
                               const fr_vehicle_constants *vc,
                               double out[FR_VEHICLE_N_OUTPUTS]);
/* measure's values (OUTPUT_NAMES order) at time t */
void fr_vehicle_measure(const fr_vehicle_state *x, double t, const double roads[4],
                        const fr_bump bumps[4], const fr_vehicle_constants *vc,
                        double out[FR_VEHICLE_N_OUTPUTS]);
bool fr_vehicle_check_state(const fr_vehicle_state *x);

#if defined(__GNUC__) && !defined(FR_EXPORT_PHYSICS)
#pragma GCC visibility pop
#endif

#endif
