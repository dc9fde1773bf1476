/* The full car's physics: fuzzyride/fmus/vehicle.py in C (vehicle.h says how). */
#include "vehicle.h"

#include <math.h>

static const int CORNER_OFFSET[4] = {6, 9, 12, 15};
/* BUMP_PATTERNS: which corners (fl, fr, rl, rr) meet the bump */
static const bool BUMP_PATTERNS[FR_VEHICLE_N_BUMP_PATTERNS][4] = {
    {true, true, true, true},    /* axle */
    {true, false, true, false},  /* left */
    {false, true, false, true},  /* right */
    {true, false, false, true},  /* diagonal */
};
/* _ZEROS: k of derivatives at x itself (_rates) */
static const double ZEROS[FR_VEHICLE_N_STATES] = {0.0};

int fr_vehicle_corner_offset(int i)
{
    return CORNER_OFFSET[i];
}

double fr_vehicle_wheelbase(const fr_vehicle_params *vp)
{
    return vp->a + vp->b;
}

void fr_vehicle_positions(const fr_vehicle_params *vp, double x[4], double y[4])
{
    double hf = 0.5 * vp->track_front, hr = 0.5 * vp->track_rear;
    x[0] = vp->a;
    y[0] = hf;
    x[1] = vp->a;
    y[1] = -hf;
    x[2] = -vp->b;
    y[2] = hr;
    x[3] = -vp->b;
    y[3] = -hr;
}

void fr_vehicle_corner_sprung_masses(const fr_vehicle_params *vp, double out[4])
{
    double front = 0.5 * vp->mass * vp->b / fr_vehicle_wheelbase(vp);
    double rear = 0.5 * vp->mass * vp->a / fr_vehicle_wheelbase(vp);
    out[0] = front;
    out[1] = front;
    out[2] = rear;
    out[3] = rear;
}

void fr_vehicle_static_tire_loads(const fr_vehicle_params *vp, double out[4])
{
    double shares[4];
    int i;
    fr_vehicle_corner_sprung_masses(vp, shares);
    for (i = 0; i < 4; i++)
        out[i] = (shares[i] + vp->corner.Mw) * FR_GRAVITY;
}

void fr_vehicle_constants_init(fr_vehicle_constants *vc, const fr_vehicle_params *vp,
                               bool passive, bool lift_off)
{
    double shares[4];
    fr_plant_params p;
    int i;
    fr_vehicle_corner_sprung_masses(vp, shares);
    for (i = 0; i < 4; i++) {
        p = vp->corner;
        p.Mb = shares[i];
        fr_plant_constants_init(&vc->corners[i], &p, passive, lift_off);
    }
    fr_vehicle_positions(vp, vc->x, vc->y);
    vc->inv_m = 1.0 / vp->mass;
    vc->inv_Iyy = 1.0 / vp->Iyy;
    vc->inv_Ixx = 1.0 / vp->Ixx;
    vc->arb[0] = vp->anti_roll_front / pow(vp->track_front, 2.0);
    vc->arb[1] = vp->anti_roll_rear / pow(vp->track_rear, 2.0);
    vc->has_bars = vp->anti_roll_front != 0.0 || vp->anti_roll_rear != 0.0;
    vc->passive = passive;
    vc->seat_x = vp->seat_x;
    vc->seat_y = vp->seat_y;
    vc->zmax = vp->corner.z1_max;
}

int fr_vehicle_corner_bumps(double amplitude, int pattern, double speed,
                            const fr_vehicle_params *vp, double start, double duration,
                            fr_bump out[4])
{
    double delay, starts[4];
    int i;
    if (pattern < 0 || pattern >= FR_VEHICLE_N_BUMP_PATTERNS)
        return 1;
    if (!(isfinite(speed) && speed > 0.0))
        return 2;
    delay = fr_vehicle_wheelbase(vp) / speed;
    starts[0] = start;
    starts[1] = start;
    starts[2] = start + delay;
    starts[3] = start + delay;
    for (i = 0; i < 4; i++) {
        out[i].a = BUMP_PATTERNS[pattern][i] ? amplitude : 0.0;
        out[i].t0 = starts[i];
        out[i].T = duration;
    }
    return 0;
}

void fr_vehicle_roads_at(double t, double h, const double roads[4], const fr_bump bumps[4],
                         fr_vehicle_stage_roads *out)
{
    bool off = true;
    double a, t0, T, r, extra;
    int i;
    for (i = 0; i < 4; i++) {
        a = bumps[i].a;
        t0 = bumps[i].t0;
        T = bumps[i].T;
        if (!(a == 0.0 || t - t0 > T || (t + h) - t0 < 0.0))
            off = false;
    }
    if (off) { /* the usual case: off every bump */
        for (i = 0; i < 4; i++) {
            r = roads[i] + 0.0;
            out->r[0][i] = r;
            out->r[1][i] = r;
            out->r[2][i] = r;
        }
        return;
    }
    for (i = 0; i < 4; i++) {
        extra = roads[i];
        a = bumps[i].a;
        t0 = bumps[i].t0;
        T = bumps[i].T;
        if (a == 0.0 || t - t0 > T || (t + h) - t0 < 0.0) {
            r = extra + 0.0;
            out->r[0][i] = r;
            out->r[1][i] = r;
            out->r[2][i] = r;
        } else {
            out->r[0][i] = extra + fr_bump_road(t, a, t0, T);
            out->r[1][i] = extra + fr_bump_road(t + 0.5 * h, a, t0, T);
            out->r[2][i] = extra + fr_bump_road(t + h, a, t0, T);
        }
    }
}

void fr_vehicle_corner_roads(double t, const double roads[4], const fr_bump bumps[4],
                             double out[4])
{
    double a, t0, T;
    int i;
    for (i = 0; i < 4; i++) {
        a = bumps[i].a;
        t0 = bumps[i].t0;
        T = bumps[i].T;
        out[i] = roads[i] + ((a == 0.0 || t - t0 < 0.0 || t - t0 > T)
                                 ? 0.0 : fr_bump_road(t, a, t0, T));
    }
}

void fr_vehicle_travels(const fr_vehicle_state *xs, const fr_vehicle_constants *vc,
                        double tr[4][2])
{
    const double *x = xs->v;
    double z = x[0], zd = x[1], th = x[2], thd = x[3], ph = x[4], phd = x[5], xi, yi;
    int i, j;
    for (i = 0; i < 4; i++) {
        j = CORNER_OFFSET[i];
        xi = vc->x[i];
        yi = vc->y[i];
        tr[i][0] = z + xi * th + yi * ph - x[j];
        tr[i][1] = zd + xi * thd + yi * phd - x[j + 1];
    }
}

void fr_vehicle_bar_forces(const double tr[4][2], const fr_vehicle_constants *vc,
                           double out[4])
{
    double kf = vc->arb[0], kr = vc->arb[1];
    double bf = kf != 0.0 ? -kf * (tr[0][0] - tr[1][0]) : 0.0;
    double br = kr != 0.0 ? -kr * (tr[2][0] - tr[3][0]) : 0.0;
    out[0] = bf;
    out[1] = -bf;
    out[2] = br;
    out[3] = -br;
}

void fr_vehicle_corner_forces(const fr_vehicle_state *x, const fr_vehicle_constants *vc,
                              const double (*tr)[2], const double *bars, double out[4][2])
{
    double own_tr[4][2], own_bars[4], z1, z2, s;
    const fr_plant_constants *c;
    int i;
    if (tr == 0) {
        fr_vehicle_travels(x, vc, own_tr);
        tr = (const double (*)[2])own_tr;
    }
    if (bars == 0) {
        fr_vehicle_bar_forces(tr, vc, own_bars);
        bars = own_bars;
    }
    for (i = 0; i < 4; i++) {
        c = &vc->corners[i];
        z1 = tr[i][0];
        z2 = tr[i][1];
        s = (z1 > c->zmax || z1 < -c->zmax) ? fr_stop_force(z1, z2, c->zmax, c->ks, c->cs)
                                            : 0.0;
        out[i][0] = -c->Ka * z1 - c->Ca * z2 + x->v[CORNER_OFFSET[i] + 2] - s + bars[i];
        out[i][1] = s;
    }
}

void fr_vehicle_derivatives(const fr_vehicle_state *x, const double us[4],
                            const double roads[4], const fr_vehicle_constants *vc,
                            double out[FR_VEHICLE_N_STATES])
{
    if (vc->has_bars) {
        fr_vehicle_derivatives_with_bars(x, us, roads, vc, out);
        return;
    }
    fr_vehicle_rates(x, ZEROS, 0.0, us, roads, vc, out);
}

void fr_vehicle_rates(const fr_vehicle_state *xs, const double k[FR_VEHICLE_N_STATES],
                      double hk, const double us[4], const double roads[4],
                      const fr_vehicle_constants *vc, double out[FR_VEHICLE_N_STATES])
{
    const double *x = xs->v;
    double z = x[0] + hk * k[0], zd = x[1] + hk * k[1], th = x[2] + hk * k[2];
    double thd = x[3] + hk * k[3], ph = x[4] + hk * k[4], phd = x[5] + hk * k[5];
    double fz = 0.0, mth = 0.0, mph = 0.0;
    double xi, yi, Ka, Ca, zmax, z3, z4, F, z1, z2, s, f, d[5];
    const fr_plant_constants *c;
    int i, j;
    out[0] = zd;
    out[1] = 0.0;
    out[2] = thd;
    out[3] = 0.0;
    out[4] = phd;
    out[5] = 0.0;
    for (i = 0; i < 4; i++) {
        c = &vc->corners[i];
        xi = vc->x[i];
        yi = vc->y[i];
        j = CORNER_OFFSET[i];
        Ka = c->Ka;
        Ca = c->Ca;
        zmax = c->zmax;
        z3 = x[j] + hk * k[j];
        z4 = x[j + 1] + hk * k[j + 1];
        F = x[j + 2] + hk * k[j + 2];
        z1 = z + xi * th + yi * ph - z3;
        z2 = zd + xi * thd + yi * phd - z4;
        s = (z1 > zmax || z1 < -zmax) ? fr_stop_force(z1, z2, zmax, c->ks, c->cs) : 0.0;
        f = -Ka * z1 - Ca * z2 + F - s; /* the corner's force on the body */
        fz += f;
        mth += xi * f;
        mph += yi * f;
        fr_derivatives(z1, z2, z3, z4, F, us[i], roads[i], c, d); /* wheel and actuator */
        out[j] = z4;
        out[j + 1] = d[3];
        out[j + 2] = d[4];
    }
    out[1] = fz * vc->inv_m;
    out[3] = mth * vc->inv_Iyy;
    out[5] = mph * vc->inv_Ixx;
}

void fr_vehicle_derivatives_with_bars(const fr_vehicle_state *xs, const double us[4],
                                      const double roads[4], const fr_vehicle_constants *vc,
                                      double out[FR_VEHICLE_N_STATES])
{
    const double *x = xs->v;
    double tr[4][2], bars[4], forces[4][2], fz = 0.0, mth = 0.0, mph = 0.0, f, d[5];
    const fr_plant_constants *c;
    int i, j;
    fr_vehicle_travels(xs, vc, tr);
    fr_vehicle_bar_forces((const double (*)[2])tr, vc, bars);
    fr_vehicle_corner_forces(xs, vc, (const double (*)[2])tr, bars, forces);
    for (i = 0; i < 4; i++) {
        f = forces[i][0];
        fz += f;
        mth += vc->x[i] * f;
        mph += vc->y[i] * f;
        c = &vc->corners[i];
        j = CORNER_OFFSET[i];
        fr_derivatives(tr[i][0], tr[i][1], x[j], x[j + 1], x[j + 2], us[i], roads[i], c, d);
        out[j] = x[j + 1];
        out[j + 1] = d[3] - bars[i] * c->inv_Mw;
        out[j + 2] = d[4];
    }
    out[0] = x[1];
    out[1] = fz * vc->inv_m;
    out[2] = x[3];
    out[3] = mth * vc->inv_Iyy;
    out[4] = x[5];
    out[5] = mph * vc->inv_Ixx;
}

fr_vehicle_state fr_vehicle_stage(const fr_vehicle_state *x,
                                  const double k[FR_VEHICLE_N_STATES], double h,
                                  const fr_vehicle_stage_forces *stage_forces, int which)
{
    fr_vehicle_state xs;
    int i;
    for (i = 0; i < FR_VEHICLE_N_STATES; i++)
        xs.v[i] = x->v[i] + h * k[i];
    if (stage_forces != 0)
        for (i = 0; i < 4; i++)
            if (stage_forces->has[i])
                xs.v[CORNER_OFFSET[i] + 2] = stage_forces->f[i][which];
    return xs;
}

fr_vehicle_state fr_vehicle_rk4(const fr_vehicle_state *x, double h, const double us[4],
                                const fr_vehicle_stage_roads *stage_roads,
                                const fr_vehicle_constants *vc, const double *k1_in,
                                const fr_vehicle_stage_forces *stage_forces,
                                double *k1_out)
{
    const double *r0 = stage_roads->r[0], *rm = stage_roads->r[1], *r1 = stage_roads->r[2];
    double own_k1[FR_VEHICLE_N_STATES], k2[FR_VEHICLE_N_STATES], k3[FR_VEHICLE_N_STATES];
    double k4[FR_VEHICLE_N_STATES], h2, h6;
    const double *k1 = k1_in;
    fr_vehicle_state xs, y;
    int i;
    if (k1 == 0) {
        fr_vehicle_derivatives(x, us, r0, vc, own_k1);
        k1 = own_k1;
    }
    h2 = 0.5 * h;
    if (stage_forces == 0 && !vc->has_bars) { /* the usual case: no state built */
        fr_vehicle_rates(x, k1, h2, us, rm, vc, k2);
        fr_vehicle_rates(x, k2, h2, us, rm, vc, k3);
        fr_vehicle_rates(x, k3, h, us, r1, vc, k4);
    } else {
        xs = fr_vehicle_stage(x, k1, h2, stage_forces, 0);
        fr_vehicle_derivatives(&xs, us, rm, vc, k2);
        xs = fr_vehicle_stage(x, k2, h2, stage_forces, 0);
        fr_vehicle_derivatives(&xs, us, rm, vc, k3);
        xs = fr_vehicle_stage(x, k3, h, stage_forces, 1);
        fr_vehicle_derivatives(&xs, us, r1, vc, k4);
    }
    h6 = h / 6.0;
    for (i = 0; i < FR_VEHICLE_N_STATES; i++)
        y.v[i] = x->v[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    if (k1_out != 0)
        for (i = 0; i < FR_VEHICLE_N_STATES; i++)
            k1_out[i] = k1[i];
    return y;
}

bool fr_vehicle_stiff(double F, double u, double h, const fr_plant_constants *c)
{
    return h * fr_force_stiffness(F, u, c) > FR_STIFF_LIMIT;
}

double fr_vehicle_soft_band(double u, double h, const fr_plant_constants *c)
{
    double room = FR_STIFF_LIMIT - c->beta * h, k;
    if (!(room > 0.0))
        return INFINITY;
    k = c->stiff_rate * (u > 0.0 ? u : -u) * h / room;
    return k * k * c->A_p * (1.0 + 1e-6) + 1e-9;
}

bool fr_vehicle_surely_holds(const fr_vehicle_state *x, const fr_vehicle_state *y, int i,
                             double u, bool has_band, double band,
                             const fr_vehicle_constants *vc)
{
    int j = CORNER_OFFSET[i] + 2;
    double fs = vc->corners[i].F_supply, d0, d1;
    if (!has_band)
        return false;
    d0 = (u > 0.0 ? x->v[j] : -x->v[j]) - fs;
    d1 = (u > 0.0 ? y->v[j] : -y->v[j]) - fs;
    return (d1 > band || d1 < -band) && ((d0 > 0.0) == (d1 > 0.0));
}

bool fr_vehicle_rk4_fails(double F0, double F1, double u, double h,
                          const fr_plant_constants *c)
{
    double sigma;
    if (fr_vehicle_stiff(F1, u, h, c))
        return true;
    sigma = u > 0.0 ? 1.0 : -1.0;
    return (c->F_supply - sigma * F0) * (c->F_supply - sigma * F1) <= 0.0;
}

fr_vehicle_state fr_vehicle_stiff_step(const fr_vehicle_state *xs, double t, double h,
                                       const double us[4], const double roads[4],
                                       const fr_bump bumps[4],
                                       const fr_vehicle_constants *vc, const int *stiff,
                                       int n_stiff,
                                       const fr_vehicle_stage_roads *stage_roads,
                                       const double *k1)
{
    const double *x = xs->v;
    fr_vehicle_stage_roads own_roads;
    double own_k1[FR_VEHICLE_N_STATES], implicit[4], F, u, z2, z2_rate, F1, I0, I1, fm, fe;
    bool has_implicit[4] = {false, false, false, false};
    fr_vehicle_stage_forces stage_forces;
    const fr_plant_constants *c;
    fr_vehicle_state y;
    int n, i, j;
    if (stage_roads == 0) {
        fr_vehicle_roads_at(t, h, roads, bumps, &own_roads);
        stage_roads = &own_roads;
    }
    if (k1 == 0) {
        fr_vehicle_derivatives(xs, us, stage_roads->r[0], vc, own_k1);
        k1 = own_k1;
    }
    for (i = 0; i < 4; i++) {
        stage_forces.has[i] = false;
        stage_forces.f[i][0] = 0.0;
        stage_forces.f[i][1] = 0.0;
        implicit[i] = 0.0;
    }
    for (n = 0; n < n_stiff; n++) {
        i = stiff[n];
        c = &vc->corners[i];
        j = CORNER_OFFSET[i];
        F = x[j + 2];
        u = us[i];
        z2 = x[1] + vc->x[i] * x[3] + vc->y[i] * x[5] - x[j + 1];
        z2_rate = k1[1] + vc->x[i] * k1[3] + vc->y[i] * k1[5] - k1[j + 1];
        F1 = fr_implicit_force(F, z2 + 0.5 * h * z2_rate, u, h, c);
        fr_transient_moments(h * (fr_force_stiffness(F, u, c) - c->beta), &I0, &I1);
        fm = 0.5 * (6.0 * I1 - 1.0);
        fe = 6.0 * I0 - 1.0 - 4.0 * fm;
        stage_forces.has[i] = true;
        stage_forces.f[i][0] = F1 + (F - F1) * fm;
        stage_forces.f[i][1] = F1 + (F - F1) * fe;
        implicit[i] = F1;
        has_implicit[i] = true;
    }
    y = fr_vehicle_rk4(xs, h, us, stage_roads, vc, k1, &stage_forces, 0);
    for (i = 0; i < 4; i++)
        if (has_implicit[i])
            y.v[CORNER_OFFSET[i] + 2] = implicit[i];
    return y;
}

fr_vehicle_state fr_vehicle_step(const fr_vehicle_state *xs, double t, double h,
                                 const double us[4], const double roads[4],
                                 const fr_bump bumps[4], const fr_vehicle_constants *vc)
{
    const double *x = xs->v;
    fr_vehicle_stage_roads stage_roads;
    int active[4], stiff[4], more[4], n_active = 0, n_stiff = 0, n_more, i, j, m, n;
    bool has_soft[4] = {false, false, false, false}, in_stiff;
    double soft[4] = {0.0, 0.0, 0.0, 0.0}, k1[FR_VEHICLE_N_STATES], band, u;
    const double *k1p = 0;
    const fr_plant_constants *c;
    fr_vehicle_state y;
    fr_vehicle_roads_at(t, h, roads, bumps, &stage_roads);
    if (vc->passive)
        return fr_vehicle_rk4(xs, h, us, &stage_roads, vc, 0, 0, 0);
    for (i = 0; i < 4; i++) {
        j = CORNER_OFFSET[i];
        c = &vc->corners[i];
        u = us[i];
        if (u != 0.0) { /* u = 0: the force's stiffness is beta, never stiff */
            band = fr_vehicle_soft_band(u, h, c);
            if (fabs((u > 0.0 ? x[j + 2] : -x[j + 2]) - c->F_supply) > band) {
                soft[i] = band; /* surely not stiff: _stiff's test spared */
                has_soft[i] = true;
                active[n_active++] = i;
            } else if (fr_vehicle_stiff(x[j + 2], u, h, c)) {
                stiff[n_stiff++] = i;
            } else {
                active[n_active++] = i;
            }
        }
    }
    if (n_stiff == 0) {
        y = fr_vehicle_rk4(xs, h, us, &stage_roads, vc, 0, 0, k1);
        k1p = k1;
        for (m = 0; m < n_active; m++) {
            i = active[m];
            j = CORNER_OFFSET[i] + 2;
            if (!fr_vehicle_surely_holds(xs, &y, i, us[i], has_soft[i], soft[i], vc)
                && fr_vehicle_rk4_fails(x[j], y.v[j], us[i], h, &vc->corners[i]))
                stiff[n_stiff++] = i;
        }
        if (n_stiff == 0)
            return y;
    }
    for (;;) {
        y = fr_vehicle_stiff_step(xs, t, h, us, roads, bumps, vc, stiff, n_stiff,
                                  &stage_roads, k1p);
        n_more = 0;
        for (m = 0; m < n_active; m++) {
            i = active[m];
            in_stiff = false;
            for (n = 0; n < n_stiff; n++)
                if (stiff[n] == i)
                    in_stiff = true;
            j = CORNER_OFFSET[i] + 2;
            if (!in_stiff && fr_vehicle_rk4_fails(x[j], y.v[j], us[i], h, &vc->corners[i]))
                more[n_more++] = i;
        }
        if (n_more == 0)
            return y;
        for (m = 0; m < n_more; m++)
            stiff[n_stiff++] = more[m];
    }
}

fr_vehicle_state fr_vehicle_integrate(const fr_vehicle_state *x, double t, double h,
                                      const double us[4], const double roads[4],
                                      const fr_bump bumps[4],
                                      const fr_vehicle_constants *vc, double max_substep)
{
    int n = fr_substeps(h, max_substep), i;
    double dt = h / n;
    fr_vehicle_state y = *x;
    for (i = 0; i < n; i++)
        y = fr_vehicle_step(&y, t + i * dt, dt, us, roads, bumps, vc);
    return y;
}

fr_vehicle_state fr_vehicle_rest_state(void)
{
    fr_vehicle_state x;
    int i;
    for (i = 0; i < FR_VEHICLE_N_STATES; i++)
        x.v[i] = 0.0;
    return x;
}

void fr_vehicle_corner_states(const fr_vehicle_state *x, const fr_vehicle_constants *vc,
                              double out[4][5])
{
    double tr[4][2];
    int i, j;
    fr_vehicle_travels(x, vc, tr);
    for (i = 0; i < 4; i++) {
        j = CORNER_OFFSET[i];
        out[i][0] = tr[i][0];
        out[i][1] = tr[i][1];
        out[i][2] = x->v[j];
        out[i][3] = x->v[j + 1];
        out[i][4] = x->v[j + 2];
    }
}

void fr_vehicle_stop_engaged(const fr_vehicle_state *xs, const fr_vehicle_constants *vc,
                             bool out[4])
{
    const double *x = xs->v;
    double z = x[0], th = x[2], ph = x[4], zmax = vc->zmax;
    int i;
    for (i = 0; i < 4; i++)
        out[i] = fabs(z + vc->x[i] * th + vc->y[i] * ph - x[CORNER_OFFSET[i]]) > zmax;
}

void fr_vehicle_body_accelerations(const fr_vehicle_state *x,
                                   const fr_vehicle_constants *vc,
                                   const double (*forces)[2], double out[3])
{
    double own[4][2], fz = 0.0, mth = 0.0, mph = 0.0, f;
    int i;
    if (forces == 0) {
        fr_vehicle_corner_forces(x, vc, 0, 0, own);
        forces = (const double (*)[2])own;
    }
    for (i = 0; i < 4; i++) {
        f = forces[i][0];
        fz += f;
        mth += vc->x[i] * f;
        mph += vc->y[i] * f;
    }
    out[0] = fz * vc->inv_m;
    out[1] = mth * vc->inv_Iyy;
    out[2] = mph * vc->inv_Ixx;
}

double fr_vehicle_point_acceleration(const double acc[3], double px, double py)
{
    return acc[0] + px * acc[1] + py * acc[2];
}

double fr_vehicle_seat_acceleration(const fr_vehicle_state *x,
                                    const fr_vehicle_constants *vc)
{
    double acc[3];
    fr_vehicle_body_accelerations(x, vc, 0, acc);
    return fr_vehicle_point_acceleration(acc, vc->seat_x, vc->seat_y);
}

void fr_vehicle_tire_forces(const fr_vehicle_state *x, const double road_now[4],
                            const fr_vehicle_constants *vc, double out[4])
{
    int i;
    for (i = 0; i < 4; i++)
        out[i] = fr_tire_force(x->v[CORNER_OFFSET[i]], road_now[i], &vc->corners[i]);
}

void fr_vehicle_measure_vector(const fr_vehicle_state *xs, const double road_now[4],
                               const fr_vehicle_constants *vc,
                               double out[FR_VEHICLE_N_OUTPUTS])
{
    const double *x = xs->v;
    double tr[4][2], forces[4][2], acc[3], r, ft;
    const fr_plant_constants *c;
    double *o = out;
    int i, j;
    fr_vehicle_travels(xs, vc, tr);
    fr_vehicle_corner_forces(xs, vc, (const double (*)[2])tr, 0, forces);
    fr_vehicle_body_accelerations(xs, vc, (const double (*)[2])forces, acc);
    for (i = 0; i < 4; i++) {
        j = CORNER_OFFSET[i];
        c = &vc->corners[i];
        r = road_now[i];
        ft = fr_tire_force(x[j], r, c);
        *o++ = tr[i][0];
        *o++ = tr[i][1];
        *o++ = x[j];
        *o++ = x[j + 1];
        *o++ = x[j + 2];
        *o++ = fr_vehicle_point_acceleration(acc, vc->x[i], vc->y[i]);
        *o++ = r;
        *o++ = forces[i][1];
        *o++ = ft;
        *o++ = c->static_load + ft;
        *o++ = x[j] - r;
    }
    *o++ = x[0];
    *o++ = x[2];
    *o++ = x[4];
    *o++ = acc[0];
    *o++ = acc[1];
    *o++ = acc[2];
    *o = fr_vehicle_point_acceleration(acc, vc->seat_x, vc->seat_y);
}

void fr_vehicle_measure(const fr_vehicle_state *x, double t, const double roads[4],
                        const fr_bump bumps[4], const fr_vehicle_constants *vc,
                        double out[FR_VEHICLE_N_OUTPUTS])
{
    double road_now[4];
    fr_vehicle_corner_roads(t, roads, bumps, road_now);
    fr_vehicle_measure_vector(x, road_now, vc, out);
}

bool fr_vehicle_check_state(const fr_vehicle_state *x)
{
    int i;
    for (i = 0; i < FR_VEHICLE_N_STATES; i++)
        if (!isfinite(x->v[i]))
            return false;
    return true;
}
