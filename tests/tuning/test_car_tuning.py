"""Tuning on the full car (``tune --vehicle full``, issue 24) with real FMUs: the worst
corner's J against the quarter car's on the decoupled car (SPEC §12), one design against
the same design per axle, the front and rear designs where they belong, the car's ride
objectives against ``ride`` on the car, a tiny GA run that resumes to the uninterrupted result,
the checkpoint's guard on the vehicle settings, and the executors (local processes, a
Dask LocalCluster on loopback) giving the in-process numbers.

Short simulations, stated here: a fixed communication step of 2e-4 s and a horizon of
1.0 s (the rear wheels of the default car meet the bump 0.14 s after the front ones, at
0.64-0.89 s), 1.2 s for the decoupled car's oracle (its rear wheels get 0.31 s after
their bump, more than the quarter car's 0.25 s at 1.0 s); the check at the default step
and horizon, the comparison of a resumed run with an uninterrupted one and the Dask
cluster are slow.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from fuzzyride.cosim.ride import ride
from fuzzyride.cosim.scenarios import BumpRunner, bump_scenario
from fuzzyride.cosim.tracks import car_road_from_spec
from fuzzyride.cosim.vehicles import Vehicle
from fuzzyride.errors import TuningError
from fuzzyride.fmus.vehicle import CORNERS, VehicleParameters
from fuzzyride.synthesis.design import Design, load_design, resolve_design
from fuzzyride.tuning.car import CarTuning
from fuzzyride.tuning.driver import tune
from fuzzyride.tuning.evaluation import (
    CandidateEvaluator,
    EvaluateCandidate,
    TuningSettings,
    evaluate_in_process,
)
from fuzzyride.tuning.executors import DaskExecutor, InlineExecutor, ProcessExecutor
from fuzzyride.tuning.family import family_base
from fuzzyride.tuning.fitness import RobustFitness, fitness_terms
from fuzzyride.tuning.space import (
    MU_RANGE,
    ROAD_VELOCITY_RHO_RANGE,
    AxleSpace,
    SearchSpace,
    embed_design,
)

SHORT = {"stop_time": 1.0, "step": 2e-4}
ORACLE = {"stop_time": 1.2, "step": 2e-4}
B5, B11 = bump_scenario(0.05), bump_scenario(0.11)
#: SPEC §12's decoupled car (tests/cosim/test_car.py): 4 x 290 kg, a = b, Iyy = mass a b
A = 1.4
DECOUPLED = VehicleParameters(mass=1160.0, a=A, b=A, Iyy=1160.0 * A * A)
RUN = {"population": 4, "generations": 2, "seed": 7}


def car_settings(per_axle=False, vehicle=None, run=SHORT, **kw):
    car = CarTuning(vehicle=vehicle or VehicleParameters(), per_axle=per_axle)
    return TuningSettings(space=SearchSpace(2), car=car, **run, **kw)


@pytest.fixture(scope="module")
def designs():
    return {n: resolve_design(n) for n in ("paper-C2fs", "tuned-m2")}  # with gains


@pytest.fixture(scope="module")
def default_car(fmus):
    """One design on every corner of the default car, and per axle (same passive peaks)."""
    one = car_settings().with_open_loop(fmus)
    two = dataclasses.replace(one, car=dataclasses.replace(one.car, per_axle=True))
    return one, two


# ------------------------------------------------------------------- the J oracles
@pytest.fixture(scope="module")
def decoupled(fmus):
    """The quarter car's settings and the decoupled car's (open loops simulated)."""
    return (TuningSettings(space=SearchSpace(2), **ORACLE).with_open_loop(fmus),
            car_settings(vehicle=DECOUPLED, run=ORACLE).with_open_loop(fmus))


@pytest.mark.parametrize("name", ["paper-C2fs", "tuned-m2"])
def test_the_decoupled_cars_worst_corner_J_is_the_quarter_cars(fmus, designs, decoupled,
                                                               name):
    """On the decoupled car every corner is the paper's quarter car: the worst corner's
    X(5 cm), X(11 cm), Z1 and J equal the quarter car's within 0.5 % (measured: 0 and
    2e-9 at this step)."""
    quarter, car = decoupled
    x = embed_design(designs[name], quarter.space)
    ref = CandidateEvaluator(quarter, fmus).evaluate(x)
    got = CandidateEvaluator(car, fmus).evaluate(x)
    assert ref.ok and got.ok, (ref.message, got.message)
    assert got.J == pytest.approx(ref.J, rel=5e-3)
    for n in (B5, B11):
        s, r = got.scenarios[n], ref.scenarios[n]
        assert s.X == pytest.approx(r.X, rel=5e-3) and s.X == max(s.X_corners.values())
        assert s.peak_travel == pytest.approx(r.peak_travel, rel=5e-3)
        assert s.peak_travel == max(s.peak_travel_corners.values())
        assert s.limit_hit == r.limit_hit and s.worst_corner in CORNERS
    # the one fitness formula: J of the worst corner's X5, X11 and Z1
    s5, s11 = got.scenarios[B5], got.scenarios[B11]
    terms = fitness_terms(s5.X, s11.X, s11.peak_travel, car.plant.z1_max)
    assert got.terms == terms and got.J == pytest.approx(1 / math.fsum(terms), rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper-C2fs", "tuned-m2"])
def test_the_oracle_holds_at_the_default_step_and_horizon(fmus, designs, name):
    """The same at the default step control and 1.5 s (measured: 4e-6 and 1.2e-4)."""
    quarter = TuningSettings(space=SearchSpace(2)).with_open_loop(fmus)
    car = TuningSettings(space=SearchSpace(2), car=CarTuning(vehicle=DECOUPLED)
                         ).with_open_loop(fmus)
    x = embed_design(designs[name], quarter.space)
    ref = CandidateEvaluator(quarter, fmus).evaluate(x)
    got = CandidateEvaluator(car, fmus).evaluate(x)
    assert got.J == pytest.approx(ref.J, rel=5e-3)


def test_the_same_design_per_axle_gives_the_one_designs_J(fmus, designs, default_car):
    """On the default (coupled) car: per axle with the same genes front and rear is the
    one design, bit for bit; the genes and the gains come twice."""
    one, two = default_car
    assert isinstance(two.genes, AxleSpace) and two.genes.n_var == 2 * one.space.n_var
    assert two.genes.names[0] == "front.u_c1" and two.genes.names[-1] == "rear.log10_rho2"
    x = embed_design(designs["paper-C2fs"], one.space)
    np.testing.assert_array_equal(embed_design(designs["paper-C2fs"], two.genes),
                                  np.concatenate([x, x]))
    a = CandidateEvaluator(one, fmus).evaluate(x)
    b = CandidateEvaluator(two, fmus).evaluate(np.concatenate([x, x]))
    assert a.ok and b.ok
    assert b.J == a.J and b.terms == a.terms and b.scenarios == a.scenarios
    assert b.gains == a.gains * 2
    front, rear = two.designs(b.x, gains=b.gains)
    assert (front.name, rear.name) == ("ga-front", "ga-rear")
    assert front.gains == rear.gains == one.design(a.x, gains=a.gains).gains


def test_per_axle_runs_the_front_design_in_front_and_the_rear_design_behind(
        fmus, designs, default_car):
    """Genes of paper-C2fs then of tuned-m2: each corner's X is that of a BumpRunner on the
    car with the front design (paper-C2fs's) on the front axle and the rear one (tuned-m2's) on
    the rear, against the passive car, bit for bit."""
    _, two = default_car
    f, r = (embed_design(designs[n], two.space) for n in ("paper-C2fs", "tuned-m2"))
    ev = CandidateEvaluator(two, fmus).evaluate(np.concatenate([f, r]))
    assert ev.ok, ev.message
    front, rear = two.designs(ev.x, gains=ev.gains)
    for d, n in ((front, "paper-C2fs"), (rear, "tuned-m2")):
        np.testing.assert_allclose(d.c + d.d + d.rho, designs[n].c + designs[n].d
                                   + designs[n].rho, rtol=1e-9)
    opts = dict(vehicle=Vehicle.car(), fmus=fmus, **SHORT)
    with BumpRunner(front, rear_design=rear, **opts) as car, \
            BumpRunner(None, **opts) as passive:
        for n, a in ((B5, 0.05), (B11, 0.11)):
            want = car.run(a).ratios(passive.run(a))
            got = ev.scenarios[n].X_corners
            for k in CORNERS:
                assert got[k] == want[k], (n, k)


def test_a_road_velocity_candidate_on_the_car_reads_each_corners_tire_deflection(fmus):
    """The road-velocity family tuned on the car (SPEC §13, issue 26): a candidate's
    corners' X are those of a BumpRunner on the car with the candidate's design, whose
    controllers read their corner's tire deflection, bit for bit; the same gains reading
    x_w give another X (the wiring is the candidate's, not the paper's)."""
    space = SearchSpace(2, rho_min=ROAD_VELOCITY_RHO_RANGE[0],
                        rho_max=ROAD_VELOCITY_RHO_RANGE[1], mu_range=MU_RANGE)
    s = TuningSettings(space=space, base=family_base(None, "road-velocity"),
                       car=CarTuning(vehicle=VehicleParameters()), **SHORT
                       ).with_open_loop(fmus)
    start = Design(name="rv", c=(0.0156,), d=(0.0702,), lam=(1.0, 0.0), rho=(0.0136, 0.0226),
                   mu=(0.15, 0.40), disturbance="road-velocity")
    ev = CandidateEvaluator(s, fmus).evaluate(embed_design(start, space))
    assert ev.ok, ev.message
    design = s.design(ev.x, gains=ev.gains)
    assert design.controller_z3 == "tire_deflection" and design.mu == pytest.approx(start.mu)
    on_x_w = dataclasses.replace(design, disturbance="road", mu=None)
    assert on_x_w.controller_z3 == "x_w"
    opts = dict(vehicle=Vehicle.car(), fmus=fmus, **SHORT)
    with BumpRunner(design, **opts) as car, BumpRunner(on_x_w, **opts) as paper, \
            BumpRunner(None, **opts) as passive:
        for n, a in ((B5, 0.05), (B11, 0.11)):
            open_loop = passive.run(a)
            want = car.run(a).ratios(open_loop)
            other = paper.run(a).ratios(open_loop)
            for k in CORNERS:
                assert ev.scenarios[n].X_corners[k] == want[k], (n, k)
                assert abs(other[k] / want[k] - 1.0) > 1e-3, (n, k)


def test_a_rear_design_out_of_order_is_a_penalty_naming_the_rear(fmus, default_car):
    _, two = default_car
    good = embed_design(load_design("paper-C2fs"), two.space)
    bad = np.array([0.5, 0.0, 1.0, 1.0])  # zero-width transition
    ev = CandidateEvaluator(two, fmus).evaluate(np.concatenate([good, bad]))
    assert ev.status == "ordering" and ev.message.startswith("rear: ")


# -------------------------------------------------------------- robust on the car
def test_the_cars_robust_objectives_are_its_seat_comfort_and_worst_tire(fmus, designs,
                                                                        decoupled):
    """The robust fitness on the (decoupled: paper-C2fs clears the stop at 11 cm there,
    not on the default car's rear corners) car: aw_seat and av_total are car_ride's on
    the same 10 m road, tire_load the largest of the four corners' RMS tire load ratios,
    J5 the seat's a_w. Its grid is cut to the 5 cm bump (small and mid) and 11 cm."""
    on_road = ("C", 20.0, 10.0, 1)
    fit = RobustFitness(small=(0.05,), mid=(0.05,), variants=((),), ride=on_road,
                        vehicle="full", objectives=("aw_seat", "av_total", "tire_load"))
    s = car_settings(fitness=fit, vehicle=DECOUPLED, run=ORACLE,
                     open_loop=decoupled[1].open_loop)  # the same two bumps
    assert s.bump_scenarios == (B5, B11)
    x = embed_design(designs["paper-C2fs"], s.space)
    ev = CandidateEvaluator(s, fmus).evaluate(x)
    assert ev.ok, ev.message
    road = car_road_from_spec("iso8608:C", vehicle=DECOUPLED, speed=20.0, length=10.0,
                              step=SHORT["step"], seed=1)
    m = ride(s.design(ev.x, gains=ev.gains), road, vehicle=Vehicle.car(DECOUPLED),
             fmus=fmus, step=SHORT["step"])
    tire = max(m.corners[k]["rms_tire_load_ratio"] for k in CORNERS)
    aw_seat, av_total, tire_load = ev.objectives
    assert aw_seat == pytest.approx(m.aw_seat, rel=1e-12)
    assert av_total == pytest.approx(m.av_total, rel=1e-12)
    assert tire_load == pytest.approx(tire, rel=1e-12)
    assert ev.terms[4] == pytest.approx(1000.0 * m.aw_seat, rel=1e-12)  # J5: the seat
    # every bump of the robust grid ran on the car, judged on its worst corner
    assert all(hasattr(ev.scenarios[n], "worst_corner") for n in s.bump_scenarios)


@pytest.mark.parametrize("make, message", [
    (lambda: RobustFitness(vehicle="full", variants=((), (("Mb", 350.0),))),
     "the car has no Mb"),
    (lambda: RobustFitness(variants=((), (("mass", 1400.0),))), "mass is the car's body"),
    (lambda: RobustFitness(objectives=("aw_seat", "X_0_5"), ride=("C", 20.0, 10.0, 1)),
     "only with the full car"),
    (lambda: car_settings(fitness=RobustFitness()), "the fitness judges the quarter car"),
    (lambda: TuningSettings(space=SearchSpace(2), fitness=RobustFitness(
        vehicle="full", variants=((),))), "settings run the quarter car"),
    (lambda: CarTuning(pattern="zigzag"), "bump pattern 'zigzag'"),
    (lambda: CarTuning(speed=-1.0), "speed"),
    (lambda: CarTuning(vehicle=VehicleParameters(a=-1.0)), "vehicle"),
])
def test_what_the_cars_tuning_does_not_take_is_refused_in_one_line(make, message):
    with pytest.raises(ValueError, match=message) as info:
        make()
    assert "\n" not in str(info.value)


def test_the_car_tuning_on_another_pattern_with_early_stop_scores_as_without(native_fmus):
    """A candidate's scores on the car's diagonal bump with the early stop are those of
    the whole horizon (tests/cli/test_vehicle_flags.py checks the car's early stop on
    sweeps), and the diagonal bump is not the axle one."""
    scores = {}
    for pattern, early in (("diagonal", False), ("diagonal", True), ("axle", False)):
        settings = TuningSettings(
            space=SearchSpace(2), car=CarTuning(pattern=pattern), early_stop=early,
            **SHORT).with_open_loop(native_fmus)
        x = embed_design(load_design("paper-C2fs"), settings.space)
        got = evaluate_in_process(settings, native_fmus, x)
        assert got.status == "ok", got
        scores[pattern, early] = got.scenarios
    assert scores["diagonal", True] == scores["diagonal", False]
    assert scores["diagonal", False] != scores["axle", False]


# ------------------------------------------------------------ runs and checkpoints
def test_a_car_checkpoint_refuses_other_vehicle_settings(fmus, default_car, tmp_path):
    """The checkpoint of a car run (one generation of two: a resumed run is the CLI test's)
    refuses, in one line and before any evaluation, other vehicle settings and the
    quarter car."""
    one = default_car[0]
    ckpt = tmp_path / "car.pkl"
    small = {**RUN, "population": 2, "generations": 1}
    first = tune(one, workers=0, fmus=fmus, checkpoint=ckpt, **small)
    assert len(first.history) == 1 and first.rear_design is None
    m = first.metrics()
    assert m["settings"]["vehicle"]["per_axle"] is False
    assert set(m["worst_corner"]) == {B5, B11} and m["X_5cm"] == first.best.scenarios[B5].X
    more = {**small, "generations": 2}
    for changed, key in ((dataclasses.replace(one.car, speed=25.0), "vehicle.speed"),
                         (dataclasses.replace(one.car, per_axle=True), "vehicle.per_axle"),
                         (dataclasses.replace(one.car, vehicle=DECOUPLED), "vehicle.body.")):
        other = dataclasses.replace(one, car=changed, open_loop=())
        with pytest.raises(TuningError, match=key) as info:
            tune(other, workers=0, fmus=fmus, checkpoint=ckpt, resume=True, **more)
        assert "\n" not in str(info.value)
    quarter = TuningSettings(space=SearchSpace(2), **SHORT)
    with pytest.raises(TuningError, match="vehicle"):
        tune(quarter, workers=0, fmus=fmus, checkpoint=ckpt, resume=True, **more)


@pytest.mark.slow
def test_a_stopped_per_axle_run_resumes_to_the_uninterrupted_result(fmus, default_car,
                                                                    tmp_path):
    two = default_car[1]
    whole = tune(two, workers=0, fmus=fmus, **RUN)
    ckpt = tmp_path / "car.pkl"
    tune(two, workers=0, fmus=fmus, checkpoint=ckpt, **{**RUN, "generations": 1})
    done = tune(two, workers=0, fmus=fmus, checkpoint=ckpt, resume=True, **RUN)
    assert done.best == whole.best and done.history == whole.history
    assert done.design.to_dict() == whole.design.to_dict()
    assert done.rear_design.to_dict() == whole.rear_design.to_dict()
    assert (done.design.name, done.rear_design.name) == ("ga-m2-seed7-front",
                                                         "ga-m2-seed7-rear")


@pytest.fixture(scope="module")
def per_axle_task(fmus, default_car):
    """The per-axle task, two candidates (paper-C2fs / tuned-m2 and the other way round)
    and their in-process evaluations."""
    two = default_car[1]
    task = EvaluateCandidate(two, fmus)
    f = embed_design(load_design("paper-C2fs"), two.space)
    r = embed_design(load_design("tuned-m2"), two.space)
    xs = [np.concatenate([f, r]), np.concatenate([r, f])]
    with InlineExecutor() as ex:
        ex.start(task)
        want = ex.map(xs)
    assert all(ev.ok for ev in want) and want[0].J != want[1].J
    return task, xs, want


@pytest.mark.slow
def test_local_worker_processes_give_the_in_process_evaluations(per_axle_task):
    """Two spawned workers (the CLI test runs a tune on two as well)."""
    task, xs, want = per_axle_task
    with ProcessExecutor(2) as ex:
        ex.start(task)
        assert ex.map(xs) == want


@pytest.mark.slow
def test_a_dask_cluster_gives_the_in_process_evaluations(per_axle_task, tmp_path):
    """A 2-worker Dask LocalCluster on loopback, the vehicle FMU shipped as bytes with the
    others (about 25 s on the 2 shared cores: slow)."""
    task, xs, want = per_axle_task
    assert set(task.files) == {"plant", "controller", "vehicle"}
    distributed = pytest.importorskip("distributed")
    import dask

    with dask.config.set({"temporary-directory": str(tmp_path)}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                     host="127.0.0.1", dashboard_address=None,
                                     silence_logs=50) as cluster, \
            DaskExecutor(cluster.scheduler_address) as ex:
        ex.start(task)
        assert ex.map(xs) == want


def test_the_cars_robust_objective_runs_its_payload_variants(native_fmus):
    """RobustFitness on the car: by default the nominal car and its payload (mass and
    inertias times 250/290 and 350/290); each variant's 11 cm bump score is the car's run
    of that body against that body's passive car, worst corner."""
    from fuzzyride.tuning.fitness import DEFAULT_CAR_VARIANTS, payload

    fitness = RobustFitness(vehicle="full")
    assert fitness.variants == DEFAULT_CAR_VARIANTS and len(fitness.variants) == 3
    settings = TuningSettings(space=SearchSpace(2), car=CarTuning(), fitness=fitness,
                              **SHORT).with_open_loop(native_fmus)
    heavy = dict(payload(350.0 / 290.0))
    assert heavy["mass"] == pytest.approx(1400.0)
    name = next(n for n in settings.scenarios if "mass=" in n and "0.11" in n
                and str(heavy["mass"]) in n)
    x = embed_design(load_design("paper-C2fs"), settings.space)
    got = evaluate_in_process(settings, native_fmus, x)
    assert got.status == "ok", got.message
    body = VehicleParameters().replace(**heavy)
    design = settings.design(x).with_gains(got.gains)  # the candidate as the GA decodes it
    vehicle = Vehicle.car(body)
    with BumpRunner(design, vehicle=vehicle, fmus=native_fmus, **SHORT) as car, \
            BumpRunner(None, vehicle=vehicle, fmus=native_fmus, **SHORT) as passive:
        closed, opened = car.run(0.11), passive.run(0.11)
    X = max(closed.ratios(opened).values())
    assert got.scenarios[name].X == X
    assert got.scenarios[name].peak_travel == closed.peak_travel
