"""Robust objectives of the tuning: scenario names on plant variants, the worst-case
fitness (hand values), the Pareto front (against a brute-force dominance check), the
evaluation of variants and rides (against direct runs of the same scenarios), NSGA-II
runs with checkpoint and resume, front members as designs, and the CLI's refusals.

The runs use short simulations, stated explicitly: horizon 1.0 s, step 2e-4 s, a 10 m
ride; population 4 over 2 generations.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from fuzzyride.cosim.ride import ride
from fuzzyride.cosim.roads import road_from_spec
from fuzzyride.cosim.scenarios import BumpRunner
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.synthesis.design import DesignError, load_design
from fuzzyride.tuning.checkpoint import load_checkpoint
from fuzzyride.tuning.driver import pareto_front, tune
from fuzzyride.tuning.evaluation import (
    CandidateEvaluator,
    Evaluation,
    TuningSettings,
    open_loop_peaks,
)
from fuzzyride.tuning.fitness import (
    MID_WEIGHT,
    NOT_DRIVEN,
    RIDE_WEIGHT,
    RobustFitness,
    fitness_terms,
)
from fuzzyride.tuning.outputs import save_tuning
from fuzzyride.tuning.scenario_set import bump_on, parse_scenario, ride_on
from fuzzyride.tuning.space import SearchSpace, embed_design

SHORT = {"stop_time": 1.0, "step": 2e-4}
RIDE = ("C", 20.0, 10.0, 1)
RUN = {"population": 4, "generations": 2, "seed": 5}  # with paper-C2fs in the first generation
Z = 0.08


# ------------------------------------------------------------------ names (unit)
def test_scenario_names_on_variants_round_trip():
    name = bump_on(0.11, {"Mb": 350})
    assert name == "bump:0.11@Mb=350.0"
    sc = parse_scenario(name)
    assert (sc.kind, sc.amplitude, sc.variant) == ("bump", 0.11, (("Mb", 350.0),))
    assert sc.plant().Mb == 350.0 and sc.plant().Kt == PlantParameters().Kt
    assert bump_on(0.05) == "bump:0.05"  # the paper's scenario names are unchanged
    two = bump_on(0.3, {"Kt": 171000.0, "Mb": 250.0})
    assert two == "bump:0.3@Kt=171000.0,Mb=250.0" and parse_scenario(two).name == two
    r = ride_on("c", 20, 50, 1, {"Mb": 250})
    assert r == "ride:C,20.0,50.0,1@Mb=250.0"
    sc = parse_scenario(r)
    assert (sc.kind, sc.road_class, sc.speed, sc.length, sc.road_seed) == (
        "ride", "C", 20.0, 50.0, 1)


@pytest.mark.parametrize("name, message", [
    ("bump:-0.1", "amplitude must be a number > 0"),
    ("bump:x", "scenario 'bump:x'"),
    ("ride:Z,20,50,1", "ISO 8608 class A-H"),
    ("ride:C,20,50", "scenario 'ride:C,20,50'"),
    ("bump:0.1@Mx=3", "plant parameter 'Mx' is not one of"),
    ("bump:0.1@Mb=-5", "Mb"),
    ("bump:0.1@Mb", "NAME=VALUE"),
    ("sine:0.1", "must be bump:AMPLITUDE or ride:CLASS,SPEED,LENGTH,SEED"),
])
def test_bad_scenario_names_are_refused_in_one_line(name, message):
    with pytest.raises(ValueError, match=message) as info:
        parse_scenario(name)
    assert "\n" not in str(info.value)


# ------------------------------------------------------------- the fitness (unit)
def _metrics(fit: RobustFitness, X: dict, travel: dict, rides: dict):
    """Synthetic metrics: X and peak travel by scenario name, ride values by name."""
    out = {}
    for n in fit.scenarios:
        if n in rides:
            a, t, lift = rides[n]
            out[n] = SimpleNamespace(aw_body_acc=a, rms_tire_load_ratio=t,
                                     lift_off_fraction=lift)
        else:
            out[n] = SimpleNamespace(X=X.get(n, 0.1), peak_travel=travel.get(n, 0.02))
    return out


def test_robust_cost_is_the_worst_variant_with_hand_values():
    fit = RobustFitness(small=(0.03, 0.05), mid=(0.065, 0.08), ride=RIDE,
                        variants=((), {"Mb": 350.0}), on_variants="all",
                        objectives=("X_0_5", "X_max_mid", "aw"))
    heavy = (("Mb", 350.0),)
    X = {bump_on(0.03): 0.30, bump_on(0.05): 0.40, bump_on(0.065): 2.0, bump_on(0.08): 2.5,
         bump_on(0.11): 0.5, bump_on(0.03, heavy): 0.35, bump_on(0.05, heavy): 0.45,
         bump_on(0.065, heavy): 3.0, bump_on(0.08, heavy): 1.0, bump_on(0.11, heavy): 0.7}
    travel = {bump_on(0.11): 0.07, bump_on(0.11, heavy): 0.075}
    rides = {ride_on(*RIDE): (0.6, 0.4, 0.0), ride_on(*RIDE, heavy): (0.5, 0.35, 0.01)}
    m = _metrics(fit, X, travel, rides)
    J, terms = fit(m, Z)
    # nominal: J1(0.40) + 0 + 0 + 100 (2.5 - 1) + 1000 * 0.6
    nominal = (*fitness_terms(0.40, 0.5, 0.07, Z), MID_WEIGHT * 1.5, RIDE_WEIGHT * 0.6, 0)
    # heavy: J1(0.45) + J2(0.7) + 0 + 100 (3.0 - 1) + 1000 * 0.5
    heavy_terms = (*fitness_terms(0.45, 0.7, 0.075, Z), MID_WEIGHT * 2.0, RIDE_WEIGHT * 0.5, 0)
    worst = max(nominal, heavy_terms, key=sum)
    assert terms == pytest.approx(worst) and J == pytest.approx(1.0 / sum(worst))
    assert sum(heavy_terms) > sum(nominal)  # the heavy car is the worst case here
    F, G = fit.objectives_of(m, Z)
    assert F == pytest.approx((0.45, 3.0, 0.6))  # each objective's worst over the variants
    assert G == pytest.approx((0.075 - Z * (1 - 1e-4),))  # < 0: no stop contact
    # a stop contact on one variant: J3 there and the constraint > 0
    hit = _metrics(fit, X, {**travel, bump_on(0.11, heavy): Z}, rides)
    _, hit_terms = fit(hit, Z)
    assert hit_terms[2] == 1e6 and fit.objectives_of(hit, Z)[1][0] > 0
    # a limit past its bound: 1e6 (1 + relative excess) and its constraint's excess
    lim = dataclasses.replace(fit, limits=(("tire_load", 0.38),))
    J_lim, lim_terms = lim(m, Z)
    assert lim_terms[5] == pytest.approx(1e6 * (1 + 0.02 / 0.38))
    assert lim.objectives_of(m, Z)[1][1] == pytest.approx(0.4 - 0.38)
    # the bumps decide whether the road is driven: not after a stop contact
    assert fit.rides == (ride_on(*RIDE), ride_on(*RIDE, heavy))
    assert fit.scenarios[-2:] == fit.rides  # simulated last
    assert fit.bumps_feasible(m, Z) and not fit.bumps_feasible(hit, Z)
    assert not dataclasses.replace(fit, limits=(("X_max_mid", 2.9),)).bumps_feasible(m, Z)
    undriven = {k: v for k, v in hit.items() if k not in fit.rides}
    _, und_terms = lim(undriven, Z)
    assert und_terms[4] == 0.0 and und_terms[5] == 0.0 and und_terms[2] == 1e6
    F_u, G_u = lim.objectives_of(undriven, Z)
    assert F_u[2] == NOT_DRIVEN and G_u[0] > 0 and G_u[1] == 0.0


def test_the_default_variants_run_only_the_large_bump():
    fit = RobustFitness()
    assert fit.scenarios[:2] == ("bump:0.05", "bump:0.11")  # as the paper's fitness
    on_variants = [n for n in fit.scenarios if "@" in n]
    assert on_variants == ["bump:0.11@Mb=250.0", "bump:0.11@Mb=350.0"]
    m = _metrics(fit, {"bump:0.05": 0.4, "bump:0.11@Mb=350.0": 0.9},
                 {"bump:0.11@Mb=250.0": 0.079999}, {})
    rows = fit.per_variant(m, Z)
    assert [r["X_0_5"] for r in rows] == [0.4, 0.4, 0.4]  # from the nominal car
    assert [r["X_11"] for r in rows] == [0.1, 0.1, 0.9]
    assert rows[1]["stop_margin"] < 0 < rows[0]["stop_margin"]


@pytest.mark.parametrize("kw, message", [
    ({"variants": ({"Mb": 250.0},)}, "first plant variant .* is the nominal car"),
    ({"objectives": ("aw", "X_0_5")}, "need a ride"),
    ({"objectives": ("X_0_5", "speed")}, "'speed' is not one of"),
    ({"objectives": ("X_0_5", "X_0_5")}, "name one twice"),
    ({"small": (0.2,)}, "small bump"),
    ({"on_variants": "some"}, "on_variants 'some'"),
    ({"variants": ((), {"Mq": 1.0})}, "'Mq' is not one of"),
])
def test_bad_robust_fitnesses_are_refused(kw, message):
    with pytest.raises(ValueError, match=message):
        RobustFitness(**kw)


# ----------------------------------------------------------------- the front (unit)
def _ev(i, F, G=(-1.0,), status="ok", cost=1.0):
    return Evaluation(x=(float(i),), status=status, cost=cost, J=1.0 / cost,
                      objectives=tuple(F), constraints=tuple(G))


def test_pareto_front_against_a_brute_force_dominance_check():
    rng = np.random.default_rng(3)
    F = rng.random((120, 3))
    G = rng.choice([-1.0, 0.0, 0.5], size=120, p=[0.6, 0.2, 0.2])
    evs = [_ev(i, F[i], (G[i],)) for i in range(120)]
    evs.append(_ev(500, (0.0, 0.0, 0.0), status="failed"))  # penalised: never on it
    evs.append(evs[0])  # the same candidate twice: once
    feasible = [i for i in range(120) if G[i] <= 0.0]

    def dominated(i):
        return any(np.all(F[j] <= F[i]) and np.any(F[j] < F[i]) for j in feasible if j != i)

    expected = {float(i) for i in feasible if not dominated(i)}
    front = pareto_front(evs)
    assert {ev.x[0] for ev in front} == expected and len(front) == len(expected)
    assert [ev.objectives for ev in front] == sorted(ev.objectives for ev in front)
    assert pareto_front([_ev(1, (1, 1), (0.1,))]) == []
    # equal objectives, other x: the one of lowest cost stands for them
    twins = [_ev(1, (0.5, 0.5), cost=3.0), _ev(2, (0.5, 0.5), cost=2.0), _ev(3, (0.4, 0.9))]
    assert [ev.x for ev in pareto_front(twins)] == [(3.0,), (2.0,)]


# -------------------------------------------------- evaluation with real FMUs
@pytest.fixture(scope="module")
def robust_settings(fmus):
    fit = RobustFitness(small=(0.05,), mid=(0.07,), ride=RIDE, on_variants="all",
                        variants=((), {"Mb": 350.0}), objectives=("X_0_5", "aw"))
    return TuningSettings(space=SearchSpace(2), fitness=fit, **SHORT).with_open_loop(fmus)


def test_variant_and_ride_metrics_equal_direct_runs(robust_settings, fmus):
    s = robust_settings
    heavy = PlantParameters().replace(Mb=350.0)
    # the open loop of each variant's bump is that variant's passive car
    assert dict(s.open_loop)["bump:0.07@Mb=350.0"] == open_loop_peaks(
        fmus, plant=heavy, amplitudes=(0.07,), **SHORT)[0]
    x = embed_design(load_design("paper-C2fs"), s.space)
    ev = CandidateEvaluator(s, fmus)
    e = ev.evaluate(x)
    ev.close()
    assert e.status == "ok", e.message
    design = s.design(x, gains=e.gains)
    with BumpRunner(design, fmus=fmus, plant=heavy, **SHORT) as r:
        r7 = r.run(0.07)
    X7 = r7.peak_body_acc / dict(s.open_loop)["bump:0.07@Mb=350.0"]
    assert e.scenarios["bump:0.07@Mb=350.0"].X == X7
    road = road_from_spec("iso8608:C", speed=20.0, length=10.0, step=SHORT["step"], seed=1)
    direct = ride(design, road, fmus=fmus, step=SHORT["step"], plant={"Mb": 350.0},
                  spectra=False)
    heavy_ride = e.scenarios["ride:C,20.0,10.0,1@Mb=350.0"]
    assert heavy_ride.aw_body_acc == direct.aw_body_acc
    assert heavy_ride.rms_tire_load_ratio == direct.rms_tire_load_ratio
    nominal_ride = e.scenarios["ride:C,20.0,10.0,1"]
    assert nominal_ride.aw_body_acc != direct.aw_body_acc  # the variant mattered
    F, G = e.objectives, e.constraints
    assert F == (max(e.scenarios["bump:0.05"].X, e.scenarios["bump:0.05@Mb=350.0"].X),
                 max(nominal_ride.aw_body_acc, heavy_ride.aw_body_acc))
    assert len(G) == 1 and G[0] < 0  # paper-C2fs clears the stop at 11 cm on both cars


@pytest.fixture(scope="module")
def nsga(robust_settings, fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("nsga")
    result = tune(robust_settings, workers=0, fmus=fmus, checkpoint=out / "ckpt.pkl",
                  initial=[load_design("paper-C2fs")], **RUN)
    files = save_tuning(result, out, references={"paper-C2fs": [0.45, 0.6]})
    return result, files, out


def test_nsga2_run_writes_a_front_whose_members_load_as_designs(nsga, fmus):
    result, files, out = nsga
    assert result.evaluations == 8 and len(result.history) == 2
    assert result.front and all(ev in result.feasible for ev in result.front)
    assert pareto_front(result.feasible) == list(result.front)
    doc = json.loads(files.front.read_text())
    assert doc["format"] == "fuzzyride-front" and doc["objectives"] == ["X_0_5", "aw"]
    assert len(doc["members"]) == len(result.front)
    assert (out / "front.csv").read_text().count("\n") == len(result.front) + 1
    assert (out / "front.png").stat().st_size > 10_000
    assert min(result.front, key=lambda ev: ev.cost) == result.best
    k = len(result.front) - 1
    member = load_design(f"{files.front}#{k}")
    assert member.name.endswith(f"-front{k}") and member.gains is not None
    again = CandidateEvaluator(result.settings, fmus)
    try:  # the member is the evaluated candidate: the same objectives again
        assert again.evaluate(result.front[k].x).objectives == result.front[k].objectives
    finally:
        again.close()
    with pytest.raises(DesignError, match=r"#99: the front has members 0 to"):
        load_design(f"{files.front}#99")
    with pytest.raises(DesignError, match="not a Pareto front"):
        load_design(f"{out / 'history.json'}#0")


class _Stop(Exception):
    pass


def test_an_interrupted_nsga2_run_resumes_to_the_same_front(nsga, robust_settings, fmus,
                                                           tmp_path):
    result, _, _ = nsga
    ckpt = tmp_path / "run.pkl"

    def stop_in_generation_2(done, total, ev, seen=[]):  # noqa: B006 - a counter
        seen.append(ev)
        if len(seen) == 6:
            raise _Stop

    with pytest.raises(_Stop):
        tune(robust_settings, workers=0, fmus=fmus, checkpoint=ckpt,
             on_evaluation=stop_in_generation_2, initial=[load_design("paper-C2fs")], **RUN)
    assert len(load_checkpoint(ckpt)["history"]) == 1
    resumed = tune(robust_settings, workers=0, fmus=fmus, checkpoint=ckpt, resume=True,
                   initial=[load_design("paper-C2fs")], **RUN)
    assert resumed.resumed_from == 1
    assert resumed.front == result.front and resumed.best == result.best


# ------------------------------------------------------------------------ CLI
@pytest.mark.parametrize("args, message", [
    (["--pareto", "X_0_5"], "need 2 to 4 of"),
    (["--pareto", "X_0_5,speed"], "need 2 to 4 of"),
    (["--variant", "Mb=300"], "--variant: only with --objective robust or --pareto"),
    (["--objective", "robust", "--variant", "Mb"], "NAME=VALUE"),
    (["--objective", "robust", "--variant", "Mq=3"], "'Mq' is not one of"),
    (["--objective", "robust", "--limit", "aw=abc"], "need NAME=VALUE"),
    (["--objective", "robust", "--ride", "Z,20,50,1"], "CLASS,SPEED,LENGTH,SEED"),
    (["--objective", "robust", "--small-bumps", "0.02"], "--small-bumps is the paper's"),
])
def test_tune_cli_refuses_bad_robust_options(args, message, cli_env, tmp_path):
    out = subprocess.run([sys.executable, "-m", "fuzzyride.cli.main", "tune", "--rules", "2",
                          "--out", str(tmp_path / "o"), *args], env=cli_env,
                         capture_output=True, text=True)
    assert out.returncode == 2, out.stderr
    assert message in out.stderr and "Traceback" not in out.stderr


def _pareto_args(out):
    """A small ``fuzzyride tune --pareto`` run on short simulations (workers 0)."""
    return ["tune", "--rules", "2", "--pareto", "X_0_5,aw", "--ride", "C,20,10,1",
            "--population", "4", "--generations", "3", "--seed", "5", "--workers", "0",
            "--initial", "paper-C2fs", "--stop-time", str(SHORT["stop_time"]), "--step",
            str(SHORT["step"]), "--out", str(out), "--quiet", "--json"]


def test_a_sigkilled_pareto_run_resumes_to_the_uninterrupted_front(cli_env, tmp_path,
                                                                 sigkill_when):
    """SIGKILL during generation 2 of ``fuzzyride tune --pareto``, then ``--resume``: the
    same front.json members and best design as an uninterrupted run."""
    whole = tmp_path / "whole"
    done = subprocess.run([sys.executable, "-m", "fuzzyride.cli.main", *_pareto_args(whole)],
                          env=cli_env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    expected = json.loads((whole / "front.json").read_text())
    assert expected["references"]["paper-C2fs"]  # the reference starred on the plot
    out = tmp_path / "run"
    ckpt = out / "checkpoint.pkl"
    # generation 1 done: generation 2 is being evaluated
    sigkill_when([sys.executable, "-m", "fuzzyride.cli.main", *_pareto_args(out)], cli_env,
                 ckpt, timeout=300)
    assert 1 <= len(load_checkpoint(ckpt)["history"]) < 3 and not (out / "front.json").exists()
    resumed = subprocess.run([sys.executable, "-m", "fuzzyride.cli.main", *_pareto_args(out),
                              "--resume"], env=cli_env, capture_output=True, text=True,
                             timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    got = json.loads((out / "front.json").read_text())
    assert got["members"] == expected["members"] and got["references"] == expected["references"]
    assert (out / "best.toml").read_text() == (whole / "best.toml").read_text()
    assert json.loads(resumed.stdout)["front_size"] == len(expected["members"])
