/* The corner's physics: fuzzyride/fmus/quarter_car.py in C (corner.h says how). */
#include "corner.h"

#include <math.h>

#define FR_PI 3.141592653589793

const int FR_PLANT_SIGN[13] = {1, 1, 1, 0, 1, 1, 1, 0, 1, 1, 1, 0, 0};

void fr_plant_params_read(fr_plant_params *p, double Mb, const double corner[12])
{
    p->Mb = Mb;
    p->Mw = corner[0];
    p->Ka = corner[1];
    p->Ca = corner[2];
    p->Kt = corner[3];
    p->z1_max = corner[4];
    p->alpha = corner[5];
    p->beta = corner[6];
    p->gamma = corner[7];
    p->Ps = corner[8];
    p->A_p = corner[9];
    p->stop_stiffness = corner[10];
    p->stop_damping = corner[11];
}

void fr_plant_constants_init(fr_plant_constants *c, const fr_plant_params *p, bool passive,
                             bool lift_off)
{
    c->Ka = p->Ka;
    c->Ca = p->Ca;
    c->Kt = p->Kt;
    c->inv_Mb = 1.0 / p->Mb;
    c->inv_Mw = 1.0 / p->Mw;
    c->zmax = p->z1_max;
    c->ks = p->stop_stiffness;
    c->cs = p->stop_damping;
    c->alpha_Ap2 = p->alpha * p->A_p * p->A_p;
    c->beta = p->beta;
    c->gamma_Ap = p->gamma * p->A_p;
    c->Ps = p->Ps;
    c->inv_Ap = 1.0 / p->A_p;
    c->A_p = p->A_p;
    c->F_supply = p->Ps * p->A_p;
    c->stiff_rate = 0.5 * c->gamma_Ap * c->inv_Ap;
    c->passive = passive;
    c->static_load = (p->Mb + p->Mw) * FR_GRAVITY;
    c->ft_min = lift_off ? -c->static_load : -INFINITY;
}

double fr_bump_road(double t, double amplitude, double start, double duration)
{
    double x = t - start;
    if (x < 0.0 || x > duration)
        return 0.0;
    return 0.5 * amplitude * (1.0 - cos(2.0 * FR_PI * x / duration));
}

double fr_stop_force(double z1, double z2, double zmax, double ks, double cs)
{
    double f;
    if (z1 > zmax) {
        f = ks * (z1 - zmax) + cs * z2;
        return f > 0.0 ? f : 0.0;
    }
    if (z1 < -zmax) {
        f = ks * (z1 + zmax) + cs * z2;
        return f < 0.0 ? f : 0.0;
    }
    return 0.0;
}

double fr_valve_flow(double F, double u, double Ps, double inv_Ap)
{
    double dp;
    if (u > 0.0)
        dp = Ps - F * inv_Ap;
    else if (u < 0.0)
        dp = Ps + F * inv_Ap;
    else
        dp = Ps;
    return dp >= 0.0 ? sqrt(dp) : -sqrt(-dp);
}

double fr_tire_force(double z3, double r, const fr_plant_constants *c)
{
    double ft = c->Kt * (r - z3);
    return ft > c->ft_min ? ft : c->ft_min;
}

double fr_body_acceleration(double z1, double z2, double F, const fr_plant_constants *c,
                            double fs)
{
    return (-c->Ka * z1 - c->Ca * z2 + F - fs) * c->inv_Mb;
}

void fr_derivatives(double z1, double z2, double z3, double z4, double F, double u,
                    double r, const fr_plant_constants *c, double out[5])
{
    double zmax = c->zmax;
    double fs = (z1 > zmax || z1 < -zmax) ? fr_stop_force(z1, z2, zmax, c->ks, c->cs) : 0.0;
    double f_susp = -c->Ka * z1 - c->Ca * z2 + F - fs;
    double acc_b = f_susp * c->inv_Mb;
    double ft = c->Kt * (r - z3);
    double acc_w, dF;
    if (ft < c->ft_min)
        ft = c->ft_min;
    acc_w = (-f_susp + ft) * c->inv_Mw;
    if (c->passive)
        dF = 0.0;
    else
        dF = -c->beta * F - c->alpha_Ap2 * z2
             + c->gamma_Ap * fr_valve_flow(F, u, c->Ps, c->inv_Ap) * u;
    out[0] = z2;
    out[1] = acc_b - acc_w;
    out[2] = z4;
    out[3] = acc_w;
    out[4] = dF;
}

fr_corner_state fr_rk4_step(const fr_corner_state *xs, double t, double h, double u,
                            double road_extra, const fr_bump *bump,
                            const fr_plant_constants *c, const double *stage_forces)
{
    const double *x = xs->v;
    double a = bump->a, t0 = bump->t0, T = bump->T;
    double r0, rm, r1, h2 = 0.5 * h, h6;
    double k1[5], k2[5], k3[5], k4[5];
    fr_corner_state y;
    int i;
    if (t - t0 > T || (t + h) - t0 < 0.0) {
        r0 = rm = r1 = road_extra + 0.0;
    } else {
        r0 = road_extra + fr_bump_road(t, a, t0, T);
        rm = road_extra + fr_bump_road(t + 0.5 * h, a, t0, T);
        r1 = road_extra + fr_bump_road(t + h, a, t0, T);
    }
    fr_derivatives(x[0], x[1], x[2], x[3], x[4], u, r0, c, k1);
    fr_derivatives(x[0] + h2 * k1[0], x[1] + h2 * k1[1], x[2] + h2 * k1[2], x[3] + h2 * k1[3],
                   stage_forces ? stage_forces[0] : x[4] + h2 * k1[4], u, rm, c, k2);
    fr_derivatives(x[0] + h2 * k2[0], x[1] + h2 * k2[1], x[2] + h2 * k2[2], x[3] + h2 * k2[3],
                   stage_forces ? stage_forces[0] : x[4] + h2 * k2[4], u, rm, c, k3);
    fr_derivatives(x[0] + h * k3[0], x[1] + h * k3[1], x[2] + h * k3[2], x[3] + h * k3[3],
                   stage_forces ? stage_forces[1] : x[4] + h * k3[4], u, r1, c, k4);
    h6 = h / 6.0;
    for (i = 0; i < 5; i++)
        y.v[i] = x[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    return y;
}

double fr_force_stiffness(double F, double u, const fr_plant_constants *c)
{
    double root;
    if (u == 0.0)
        return c->beta;
    root = fabs(fr_valve_flow(F, u, c->Ps, c->inv_Ap));
    return c->beta + (root > 0.0 ? c->stiff_rate * fabs(u) / root : INFINITY);
}

double fr_implicit_force(double F0, double z2, double u, double h,
                         const fr_plant_constants *c)
{
    double b = 1.0 + h * c->beta;
    double rest = F0 - h * c->alpha_Ap2 * z2;
    double sigma, Aq, B, C, w;
    if (u == 0.0)
        return rest / b;
    sigma = u > 0.0 ? 1.0 : -1.0;
    Aq = c->A_p * b;
    B = h * c->gamma_Ap * (u > 0.0 ? u : -u);
    C = sigma * rest - Aq * c->Ps;
    w = -2.0 * C / (B + sqrt(B * B + 4.0 * Aq * (C >= 0.0 ? C : -C)));
    return sigma * c->A_p * (c->Ps - w * (w >= 0.0 ? w : -w));
}

void fr_transient_moments(double s0, double *I0, double *I1)
{
    double a, g1, G0, G1, w;
    if (s0 < 1e-6) {
        *I0 = 0.5;
        *I1 = 1.0 / 3.0;
        return;
    }
    if (s0 > 1e12) {
        *I0 = 0.0;
        *I1 = 0.0;
        return;
    }
    a = s0 <= 1.0 ? 1.0 : 1.0 / s0;
    g1 = s0 < 1.0 ? pow(1.0 - s0, 2.0) : 0.0;
    G0 = (1.0 - pow(1.0 - s0 * a, 3.0)) / (3.0 * s0);
    G1 = (a - (2.0 * s0 + 1.0) * a * a / 2.0 + (s0 * s0 + 2.0 * s0) * pow(a, 3.0) / 3.0
          - s0 * s0 * pow(a, 4.0) / 4.0);
    w = 1.0 - g1;
    *I0 = (G0 - g1) / w;
    *I1 = (G1 - 0.5 * g1) / w;
}

fr_corner_state fr_stiff_step(const fr_corner_state *x, double t, double h, double u,
                              double road_extra, const fr_bump *bump,
                              const fr_plant_constants *c)
{
    double z2 = x->v[1], F = x->v[4], d[5], F1, I0, I1, fm, fe, sf[2];
    fr_corner_state y;
    fr_derivatives(x->v[0], x->v[1], x->v[2], x->v[3], x->v[4], u,
                   road_extra + fr_bump_road(t, bump->a, bump->t0, bump->T), c, d);
    F1 = fr_implicit_force(F, z2 + 0.5 * h * d[1], u, h, c);
    fr_transient_moments(h * (fr_force_stiffness(F, u, c) - c->beta), &I0, &I1);
    fm = 0.5 * (6.0 * I1 - 1.0);
    fe = 6.0 * I0 - 1.0 - 4.0 * fm;
    sf[0] = F1 + (F - F1) * fm;
    sf[1] = F1 + (F - F1) * fe;
    y = fr_rk4_step(x, t, h, u, road_extra, bump, c, sf);
    y.v[4] = F1;
    return y;
}

fr_corner_state fr_step(const fr_corner_state *x, double t, double h, double u,
                        double road_extra, const fr_bump *bump, const fr_plant_constants *c)
{
    double sigma, au, k, band, lo, hi, F0, F1;
    if (u > 0.0) {
        sigma = 1.0;
        au = u;
    } else if (u < 0.0) {
        sigma = -1.0;
        au = -u;
    } else {
        return fr_rk4_step(x, t, h, u, road_extra, bump, c, 0);
    }
    if (c->passive)
        return fr_rk4_step(x, t, h, u, road_extra, bump, c, 0);
    k = c->stiff_rate * au * h / (FR_STIFF_LIMIT - c->beta * h);
    band = k * k * c->A_p;
    lo = c->F_supply - band;
    hi = c->F_supply + band;
    F0 = sigma * x->v[4];
    if (F0 <= lo || F0 >= hi) {
        fr_corner_state y = fr_rk4_step(x, t, h, u, road_extra, bump, c, 0);
        F1 = sigma * y.v[4];
        if ((F0 <= lo && F1 <= lo) || (F0 >= hi && F1 >= hi))
            return y;
    }
    return fr_stiff_step(x, t, h, u, road_extra, bump, c);
}

int fr_substeps(double h, double max_substep)
{
    double n = ceil(h / max_substep - 1e-9);
    return n > 1.0 ? (n < 1e9 ? (int)n : 1000000000) : 1;
}

fr_corner_state fr_integrate(const fr_corner_state *x, double t, double h, double u,
                             double road_extra, const fr_bump *bump,
                             const fr_plant_constants *c, double max_substep)
{
    int n = fr_substeps(h, max_substep), i;
    double dt = h / n;
    fr_corner_state y = *x;
    for (i = 0; i < n; i++)
        y = fr_step(&y, t + i * dt, dt, u, road_extra, bump, c);
    return y;
}

double fr_stop_step_hint(double z1, double z2, double zmax)
{
    double gap = zmax - fabs(z1);
    double rate = z1 >= 0.0 ? z2 : -z2;
    double hint = gap * rate > 0.0 ? 0.5 * gap / rate : 1.0;
    return hint < 1.0 ? hint : 1.0;
}
