/* QuarterCarPlant: the variables of fuzzyride/fmus/slaves/quarter_car_plant.py mapped to
 * the corner's physics (corner.c); no physics and no FMI here (fmi2_cs.h). */
#include <math.h>
#include <stdio.h>

#include "fmi2_cs.h"

/* the plant parameters from VR_Mb on, in PlantParameters' order */
FR_CHECK(params, VR_Mw == VR_Mb + 1 && VR_stop_damping == VR_Mb + 12);

void fr_model_reset(fr_data *d)
{
    (void)d; /* every state 0: the static equilibrium (fr_data is zeroed) */
}

void fr_model_real_set(fr_data *d, unsigned int vr)
{
    (void)d;
    (void)vr;
}

void fr_model_outputs(fr_data *d)
{
    (void)d; /* refreshed at every step */
}

static void update_outputs(fr_data *d, double t)
{
    const fr_plant_constants *c = &d->s.c;
    const double *x = d->s.x.v;
    double z1 = x[0], z2 = x[1], z3 = x[2], F = x[4];
    double fs = fr_stop_force(z1, z2, c->zmax, c->ks, c->cs);
    double r = d->r[VR_road_in] + fr_bump_road(t, d->s.bump.a, d->s.bump.t0, d->s.bump.T);
    double ft = fr_tire_force(z3, r, c);
    bool contact;
    d->r[VR_z1] = z1;
    d->r[VR_z2] = z2;
    d->r[VR_z3] = z3;
    d->r[VR_z4] = x[3];
    d->r[VR_F] = F;
    d->r[VR_body_acc] = fr_body_acceleration(z1, z2, F, c, fs);
    d->r[VR_road] = r;
    d->r[VR_stop_force] = fs;
    d->r[VR_tire_force] = ft;
    d->r[VR_tire_load] = c->static_load + ft;
    d->r[VR_tire_deflection] = z3 - r;
    d->r[VR_stop_step_limit] = fr_stop_step_hint(z1, z2, c->zmax);
    contact = fabs(z1) >= c->zmax;
    if (contact && !d->s.in_contact)
        d->i[VR_stop_contacts] += 1;
    d->s.in_contact = contact;
}

int fr_model_exit_init(fr_data *d, char *msg)
{
    fr_plant_params p;
    if (fr_refuse_reals(d, msg, VR_Mb, FR_PLANT_SIGN, 13))
        return 1;
    if (fr_refuse_real(d, msg, VR_bump_amplitude, -1)
        || fr_refuse_real(d, msg, VR_bump_start, -1)
        || fr_refuse_real(d, msg, VR_bump_duration, 1)
        || fr_refuse_real(d, msg, VR_max_substep, 1) || fr_refuse_real(d, msg, VR_u, -1)
        || fr_refuse_real(d, msg, VR_road_in, -1))
        return 1;
    fr_plant_params_read(&p, d->r[VR_Mb], &d->r[VR_Mw]);
    fr_plant_constants_init(&d->s.c, &p, d->i[VR_passive] != 0, d->i[VR_tire_lift_off] != 0);
    d->s.bump.a = d->r[VR_bump_amplitude];
    d->s.bump.t0 = d->r[VR_bump_start];
    d->s.bump.T = d->r[VR_bump_duration];
    d->s.sub_h = 0.0;
    d->s.sub_n = 1;
    update_outputs(d, d->start_time);
    return 0;
}

int fr_model_do_step(fr_data *d, double t, double h, char *msg)
{
    const fr_plant_constants *c = &d->s.c;
    double u = d->r[VR_u], road = d->r[VR_road_in], zmax = c->zmax;
    fr_corner_state x;
    if (h != d->s.sub_h) {
        d->s.sub_h = h;
        d->s.sub_n = fr_substeps(h, d->r[VR_max_substep]);
    }
    if (d->s.sub_n == 1)
        x = fr_step(&d->s.x, t, h, u, road, &d->s.bump, c);
    else
        x = fr_integrate(&d->s.x, t, h, u, road, &d->s.bump, c, d->r[VR_max_substep]);
    if ((fabs(x.v[0]) > zmax) != (fabs(d->s.x.v[0]) > zmax))
        /* the bump stop engages or releases within the step (quarter_car_plant.py) */
        x = fr_integrate(&d->s.x, t, h, u, road, &d->s.bump, c, h / FR_CONTACT_SUBSTEPS);
    if (!(isfinite(x.v[0]) && isfinite(x.v[1]) && isfinite(x.v[2]) && isfinite(x.v[3])
          && isfinite(x.v[4]))) {
        snprintf(msg, FR_MESSAGE, "state diverged to (%g, %g, %g, %g, %g) at t=%.17g s "
                 "(u = %.17g)", x.v[0], x.v[1], x.v[2], x.v[3], x.v[4], t + h, u);
        return 1;
    }
    d->s.x = x;
    update_outputs(d, t + h);
    return 0;
}
