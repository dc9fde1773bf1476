/* VehiclePlant: the variables of fuzzyride/fmus/slaves/vehicle_plant.py mapped to the full
 * car's physics (vehicle.c); no physics and no FMI here (fmi2_cs.h). */
#include <math.h>
#include <stdio.h>

#include "fmi2_cs.h"

/* The slave registers these runs of variables in order (FR_CHECK, fmi2_cs.h). */
FR_CHECK(outputs, VR_stop_step_limit == VR_z1_fl + FR_VEHICLE_N_OUTPUTS
                  && VR_seat_acc == VR_z1_fl + FR_VEHICLE_N_OUTPUTS - 1
                  && VR_z1_fr == VR_z1_fl + FR_VEHICLE_N_CORNER_OUTPUTS);
FR_CHECK(inputs, VR_u_rr == VR_u_fl + 3 && VR_road_in_rr == VR_road_in_fl + 3);
FR_CHECK(body, VR_anti_roll_rear == VR_mass + 10 && VR_stop_damping == VR_Mw + 11);
FR_CHECK(contacts, VR_stop_contacts_rr == VR_stop_contacts_fl + 3);

/* body parameters from VR_mass (VehicleParameters' order): which must be > 0, >= 0
 * (anti-roll bars) or be finite (the seat); the corner's from VR_Mw are PlantParameters'
 * without Mb (FR_PLANT_SIGN + 1) */
static const int BODY_SIGN[11] = {1, 1, 1, 1, 1, 1, 1, -1, -1, 0, 0};

void fr_model_reset(fr_data *d) { (void)d; }

void fr_model_real_set(fr_data *d, unsigned int vr)
{
    (void)d;
    (void)vr;
}

void fr_model_outputs(fr_data *d) { (void)d; }

static void update_outputs(fr_data *d, double t)
{
    fr_model_state *s = &d->s;
    double roads[4], now[4], *vec = &d->r[VR_z1_fl], hint = 1.0, zmax = s->vc.zmax;
    int i;
    for (i = 0; i < 4; i++)
        roads[i] = d->r[VR_road_in_fl + i];
    fr_vehicle_corner_roads(t, roads, s->bumps, now);
    fr_vehicle_measure_vector(&s->x, now, &s->vc, vec);
    for (i = 0; i < 4; i++) {
        double z1 = vec[i * FR_VEHICLE_N_CORNER_OUTPUTS];
        double h = fr_stop_step_hint(z1, vec[i * FR_VEHICLE_N_CORNER_OUTPUTS + 1], zmax);
        bool contact = fabs(z1) >= zmax;
        hint = h < hint ? h : hint;
        if (contact && !s->in_contact[i]) {
            d->i[VR_stop_contacts_fl + i] += 1;
            d->i[VR_stop_contacts] += 1;
        }
        s->in_contact[i] = contact;
        s->engaged[i] = fabs(z1) > zmax;
    }
    d->r[VR_stop_step_limit] = hint;
}

int fr_model_exit_init(fr_data *d, char *msg)
{
    fr_vehicle_params vp;
    double *b = &d->r[VR_mass], *c = &d->r[VR_Mw], x, y, half;
    int k;
    if (fr_refuse_reals(d, msg, VR_mass, BODY_SIGN, 11))
        return 1;
    x = d->r[VR_seat_x];
    y = d->r[VR_seat_y];
    if (!(-d->r[VR_b] <= x && x <= d->r[VR_a])) {
        snprintf(msg, FR_MESSAGE, "seat_x = %.17g m is outside the body: it must lie "
                 "between the rear axle (-b = %.17g m) and the front axle (a = %.17g m)", x,
                 -d->r[VR_b], d->r[VR_a]);
        return 1;
    }
    half = 0.5 * (d->r[VR_track_rear] + (x + d->r[VR_b]) / (d->r[VR_a] + d->r[VR_b])
                                            * (d->r[VR_track_front] - d->r[VR_track_rear]));
    if (fabs(y) > half) {
        snprintf(msg, FR_MESSAGE, "seat_y = %.17g m is outside the body: |seat_y| must be "
                 "at most the half-track %.17g m at seat_x = %.17g m", y, half, x);
        return 1;
    }
    if (fr_refuse_reals(d, msg, VR_Mw, FR_PLANT_SIGN + 1, 12))
        return 1;
    if (!(d->i[VR_bump_pattern] >= 0 && d->i[VR_bump_pattern] < FR_VEHICLE_N_BUMP_PATTERNS)) {
        snprintf(msg, FR_MESSAGE, "bump_pattern = %d must be one of 0 (axle), 1 (left), "
                 "2 (right), 3 (diagonal)", d->i[VR_bump_pattern]);
        return 1;
    }
    if (fr_refuse_real(d, msg, VR_bump_amplitude, -1)
        || fr_refuse_real(d, msg, VR_bump_start, -1)
        || fr_refuse_real(d, msg, VR_bump_duration, 1)
        || fr_refuse_real(d, msg, VR_max_substep, 1) || fr_refuse_real(d, msg, VR_speed, 1))
        return 1;
    for (k = 0; k < 4; k++)
        if (fr_refuse_real(d, msg, VR_u_fl + k, -1)
            || fr_refuse_real(d, msg, VR_road_in_fl + k, -1))
            return 1;
    vp.mass = b[0];
    vp.Ixx = b[1];
    vp.Iyy = b[2];
    vp.a = b[3];
    vp.b = b[4];
    vp.track_front = b[5];
    vp.track_rear = b[6];
    vp.seat_x = b[7];
    vp.seat_y = b[8];
    vp.anti_roll_front = b[9];
    vp.anti_roll_rear = b[10];
    /* Mb unused: each corner's sprung load is its share of the body */
    fr_plant_params_read(&vp.corner, 290.0, c);
    fr_vehicle_constants_init(&d->s.vc, &vp, d->i[VR_passive] != 0,
                              d->i[VR_tire_lift_off] != 0);
    fr_vehicle_corner_bumps(d->r[VR_bump_amplitude], d->i[VR_bump_pattern], d->r[VR_speed],
                            &vp, d->r[VR_bump_start], d->r[VR_bump_duration], d->s.bumps);
    d->s.x = fr_vehicle_rest_state();
    d->s.sub_h = 0.0;
    d->s.sub_n = 1;
    update_outputs(d, d->start_time);
    return 0;
}

int fr_model_do_step(fr_data *d, double t, double h, char *msg)
{
    fr_model_state *s = &d->s;
    double us[4], roads[4];
    bool engaged[4];
    fr_vehicle_state x;
    int i;
    for (i = 0; i < 4; i++) {
        us[i] = d->r[VR_u_fl + i];
        roads[i] = d->r[VR_road_in_fl + i];
    }
    if (h != s->sub_h) {
        s->sub_h = h;
        s->sub_n = fr_substeps(h, d->r[VR_max_substep]);
    }
    if (s->sub_n == 1)
        x = fr_vehicle_step(&s->x, t, h, us, roads, s->bumps, &s->vc);
    else
        x = fr_vehicle_integrate(&s->x, t, h, us, roads, s->bumps, &s->vc,
                                 d->r[VR_max_substep]);
    fr_vehicle_stop_engaged(&x, &s->vc, engaged);
    for (i = 0; i < 4; i++)
        if (engaged[i] != s->engaged[i]) {
            /* a bump stop engages or releases within the step (vehicle_plant.py) */
            x = fr_vehicle_integrate(&s->x, t, h, us, roads, s->bumps, &s->vc,
                                     h / FR_CONTACT_SUBSTEPS);
            break;
        }
    if (!fr_vehicle_check_state(&x)) {
        snprintf(msg, FR_MESSAGE, "state diverged at t=%.17g s (u = %.17g, %.17g, %.17g, "
                 "%.17g)", t + h, us[0], us[1], us[2], us[3]);
        return 1;
    }
    s->x = x;
    update_outputs(d, t + h);
    return 0;
}
