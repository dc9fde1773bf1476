"""GA tuning: fitness (unit), search space (unit), evaluation and the GA driver with real
FMUs, checkpoints and resume (in process and a killed ``fuzzyride tune`` subprocess).

The runs use a tiny budget (population 4, 3 generations) and short simulations, stated
explicitly: horizon 1.0 s (the bump ends at 0.75 s) and communication step 2e-4 s.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
import time

import numpy as np
import pytest

from fuzzyride.cosim.scenarios import BumpRunner, bump_scenario
from fuzzyride.errors import TuningError
from fuzzyride.fmus.build import FMUPaths
from fuzzyride.fmus.membership import check_abscissas
from fuzzyride.synthesis.design import load_design
from fuzzyride.tuning.checkpoint import load_checkpoint
from fuzzyride.tuning.driver import tune
from fuzzyride.tuning.evaluation import (
    PENALTY_COST,
    CandidateEvaluator,
    TuningSettings,
    open_loop_peaks,
)
from fuzzyride.tuning.fitness import PaperFitness, fitness, fitness_terms
from fuzzyride.tuning.outputs import save_tuning
from fuzzyride.tuning.space import SearchSpace, embed_design

Z = 0.08
SHORT = {"stop_time": 1.0, "step": 2e-4}  # the tests' explicit short simulations
RUN = {"population": 4, "generations": 3, "seed": 11}
B5, B11 = bump_scenario(0.05), bump_scenario(0.11)
S2 = TuningSettings(space=SearchSpace(2), **SHORT)  # the runs' settings (open loop computed)


def settings(space, peaks, small=(), small_peaks=(), **kw):
    """Settings with the given passive peaks at 5 and 11 cm (and at the small bumps)."""
    fit = PaperFitness.with_small_bumps(small)
    open_loop = tuple(zip(fit.scenarios, (*peaks, *small_peaks), strict=True))
    return TuningSettings(space=space, fitness=fit, open_loop=open_loop, **SHORT, **kw)


# ---------------------------------------------------------------------- fitness (unit)
def test_fitness_hand_values():
    assert fitness_terms(0.2, 0.5, 0.05, Z) == (pytest.approx(300.0), 0.0, 0.0)
    assert fitness(0.2, 0.5, 0.05, Z) == pytest.approx(1 / 300)
    # X5 = 0.5: (1500/3) (1.5)^4 = 2531.25; X11 = 0.8: 100 (1.2 - 1) = 20
    J1, J2, J3 = fitness_terms(0.5, 0.8, 0.05, Z)
    assert (J1, J2, J3) == (pytest.approx(2531.25), pytest.approx(20.0), 0.0)
    assert fitness(0.5, 0.8, 0.05, Z) == pytest.approx(1 / 2551.25)


def test_fitness_is_continuous_at_the_thresholds():
    eps = 1e-9
    below, at = fitness_terms(1 / 3 - eps, 0.5, 0.0, Z)[0], fitness_terms(1 / 3, 0.5, 0.0, Z)[0]
    assert below == pytest.approx(500.0, abs=1e-5) and at == pytest.approx(500.0)
    assert fitness_terms(0.1, 2 / 3, 0.0, Z)[1] == 0.0
    assert fitness_terms(0.1, 2 / 3 + eps, 0.0, Z)[1] == pytest.approx(0.0, abs=1e-6)


def test_fitness_J3_penalises_a_hit_of_the_limit():
    hit = Z * (1 - 0.5e-4)  # z1_max - Z1 = 0.5e-4 z1_max < 1e-4 z1_max
    free = Z * (1 - 2e-4)
    assert fitness_terms(0.2, 0.5, hit, Z)[2] == 1e6
    assert fitness_terms(0.2, 0.5, 1.2 * Z, Z)[2] == 1e6  # beyond the stop
    assert fitness_terms(0.2, 0.5, free, Z)[2] == 0.0
    assert fitness(0.2, 0.5, hit, Z) == pytest.approx(1 / (300 + 1e6))


@pytest.mark.parametrize("args", [(math.nan, 0.5, 0.0, Z), (0.2, -1.0, 0.0, Z),
                                  (0.2, 0.5, math.inf, Z), (0.2, 0.5, 0.0, 0.0)])
def test_fitness_rejects_bad_input(args):
    with pytest.raises(ValueError):
        fitness(*args)


# ----------------------------------------------------------------- search space (unit)
@pytest.mark.parametrize("m, n", [(2, 4), (3, 8), (4, 12)])
def test_search_space_layout(m, n):
    s = SearchSpace(m)
    assert s.n_var == n == len(s.names) == s.xl.size == s.xu.size
    assert s.names[:2] == ("u_c1", "u_d1") and s.names[-1] == f"log10_rho{m}"
    assert np.all(s.xl < s.xu)


def test_decode_always_orders_the_abscissas_and_encode_inverts_it():
    rng = np.random.default_rng(0)
    for m in (2, 3, 4, 5):
        s = SearchSpace(m)
        for _ in range(200):
            x = s.xl + (s.xu - s.xl) * rng.random(s.n_var)
            c, d, lam, rho = s.decode(x)
            p = [v for pair in zip(c, d, strict=True) for v in pair]
            assert all(0.0 <= a <= b <= Z for a, b in zip([0.0, *p], [*p, Z], strict=True))
            assert check_abscissas(c, d, Z) is None
            assert lam[0] == 1.0 and lam[-1] == 0.0 and len(rho) == m
            assert all(s.rho_min <= r <= s.rho_max for r in rho)
            np.testing.assert_allclose(s.encode(c, d, lam, rho), x, rtol=1e-9, atol=1e-12)


def test_decode_spreads_the_abscissas_like_sorted_uniform_samples():
    s = SearchSpace(4)  # 6 abscissas: E[p_k] = z1_max k / 7
    rng = np.random.default_rng(1)
    ps = np.array([[v for pair in zip(*s.decode(s.xl + (s.xu - s.xl) * rng.random(s.n_var))[:2],
                                      strict=True) for v in pair] for _ in range(4000)])
    np.testing.assert_allclose(ps.mean(axis=0), Z * np.arange(1, 7) / 7, atol=0.002)


def test_paper_design_round_trips():
    s = SearchSpace(4)
    c, d = (0.014864, 0.050585, 0.073383), (0.030646, 0.065626, 0.076669)
    lam, rho = (1, 0.4108, 0.9264, 0), (43.5843, 43.5843, 61.5425, 40.6836)
    c2, d2, lam2, rho2 = s.decode(s.encode(c, d, lam, rho))
    np.testing.assert_allclose(c2 + d2 + lam2 + rho2, c + d + lam + rho, rtol=1e-12)


def test_zero_width_transition_is_an_ordering_violation():
    s = SearchSpace(2)
    c, d, _, _ = s.decode([0.5, 0.0, 1.0, 1.0])
    assert c == d and "must be <" in check_abscissas(c, d, Z)


def test_bad_search_spaces_are_refused():
    for kwargs in ({"rules": 1}, {"rules": 9}, {"rules": 2, "rho_min": 0.0},
                   {"rules": 2, "rho_min": 10.0, "rho_max": 5.0}):
        with pytest.raises(ValueError):
            SearchSpace(**kwargs)


# --------------------------------------------------------- evaluation with real FMUs
@pytest.fixture(scope="module")
def peaks(fmus):
    return open_loop_peaks(fmus, **SHORT)


def test_open_loop_peaks_match_the_spec(peaks):
    assert peaks[0] == pytest.approx(4.07, rel=0.01)  # SPEC §3: 0.815 m/s^2 per cm
    assert peaks[1] > peaks[0]


def test_penalties_never_raise(fmus, peaks):
    s = settings(SearchSpace(2, rho_min=1e-9, rho_max=1e-8), peaks)
    ev = CandidateEvaluator(s, fmus)
    ordering = ev.evaluate([0.5, 0.0, -8.5, -8.5])
    assert ordering.status == "ordering" and ordering.cost == PENALTY_COST
    infeasible = ev.evaluate([0.5, 0.5, -8.5, -8.5])
    assert infeasible.status == "infeasible" and infeasible.cost == PENALTY_COST
    assert infeasible.J == pytest.approx(1 / PENALTY_COST)
    broken = CandidateEvaluator(settings(SearchSpace(2), peaks),
                                FMUPaths(plant=fmus.plant, controller=fmus.plant))
    failed = broken.evaluate([0.5, 0.5, 1.0, 1.0])
    assert failed.status == "failed" and failed.cost == PENALTY_COST and failed.message
    broken.close()
    ev.close()


def test_evaluation_matches_a_bump_runner_of_the_design(fmus, peaks):
    s = settings(SearchSpace(2), peaks)
    ev = CandidateEvaluator(s, fmus)
    x = s.space.encode((0.044539,), (0.075609,), (1.0, 0.0), (34.7462, 37.3661))
    first, again = ev.evaluate(x), ev.evaluate(x)  # FMU instances reused: same numbers
    ev.close()
    assert first.status == "ok" and first.gains is not None
    assert set(first.scenarios) == {B5, B11} and first.scenarios == again.scenarios
    with BumpRunner(s.design(x, gains=first.gains), fmus=fmus, **SHORT) as r:
        r5, r11 = r.run(0.05), r.run(0.11)
    five, eleven = first.scenarios[B5], first.scenarios[B11]
    assert five.X == r5.peak_body_acc / peaks[0] and five.peak_force == r5.peak_force
    assert eleven.X == r11.peak_body_acc / peaks[1] and eleven.peak_travel == r11.peak_travel
    assert eleven.limit_hit == r11.limit_hit
    assert first.J == fitness(five.X, eleven.X, eleven.peak_travel, Z)
    assert first.cost == pytest.approx(1 / first.J, rel=1e-12)


def test_small_bumps_join_x5_in_j1(fmus, peaks):
    """With small bumps, J1 is judged on the largest X over them and 5 cm; the X of each
    equals a bump runner's closed/passive ratio at that amplitude."""
    small = (0.005,)
    ol_small = open_loop_peaks(fmus, amplitudes=small, **SHORT)
    s = settings(SearchSpace(2), peaks, small, ol_small)
    assert s.scenarios == (B5, B11, bump_scenario(0.005))
    ev = CandidateEvaluator(s, fmus)
    x = s.space.encode((0.044539,), (0.075609,), (1.0, 0.0), (34.7462, 37.3661))
    e = ev.evaluate(x)
    ev.close()
    with BumpRunner(s.design(x, gains=e.gains), fmus=fmus, **SHORT) as r:
        X_small = r.run(0.005).peak_body_acc / ol_small[0]
    assert e.status == "ok" and e.scenarios[bump_scenario(0.005)].X == X_small
    five, eleven = e.scenarios[B5], e.scenarios[B11]
    assert e.J == fitness(max(five.X, X_small), eleven.X, eleven.peak_travel, Z)
    assert s.describe()["small_bumps"] == [0.005]
    assert "small_bumps" not in settings(SearchSpace(2), peaks).describe()


@pytest.mark.parametrize("small, peaks, message", [
    ((0.2,), (1.0, 1.0, 1.0), "small bump"),
    ((0.01,), (1.0, 1.0), "open_loop needs"),
    ((math.nan,), (1.0, 1.0, 1.0), "small bump"),
])
def test_bad_small_bumps_are_refused(small, peaks, message):
    with pytest.raises(ValueError, match=message):
        fit = PaperFitness.with_small_bumps(small)
        TuningSettings(space=SearchSpace(2), fitness=fit,
                       open_loop=tuple(zip((B5, B11), peaks, strict=False)))


def test_scenario_names_round_trip_and_bad_ones_are_refused():
    from fuzzyride.cosim.scenarios import scenario_amplitude

    for a in (0.05, 0.11, 0.0025, 1 / 3):
        assert scenario_amplitude(bump_scenario(a)) == a
    for bad in ("bump:", "bump:nan", "ride:0.05", "0.05"):
        with pytest.raises(ValueError, match="bump:AMPLITUDE"):
            scenario_amplitude(bad)
    with pytest.raises(ValueError, match="bump:AMPLITUDE"):
        TuningSettings(space=SearchSpace(2), fitness=PaperFitness(large="road:C"))


def test_a_design_with_fewer_rules_is_embedded_exactly(fmus, peaks):
    """paper-C2fs in the 3-rule space: its last rule repeated, the new transition between
    the copies; the same gains rows and the same bump results (to rounding)."""
    d = load_design("paper-C2fs")
    s2 = settings(SearchSpace(2), peaks)
    s3 = settings(SearchSpace(3), peaks)
    x3 = embed_design(d, s3.space)
    d3 = s3.design(x3)
    assert d3.lam == (1.0, 0.0, 0.0) and d3.rho[1] == pytest.approx(d3.rho[2], rel=1e-12)
    assert d3.d[0] < d3.c[1] < d3.d[1] < Z and check_abscissas(d3.c, d3.d, Z) is None
    e2 = CandidateEvaluator(s2, fmus)
    e3 = CandidateEvaluator(s3, fmus)
    a, b = e2.evaluate(embed_design(d, s2.space)), e3.evaluate(x3)
    e2.close()
    e3.close()
    assert b.gains[1] == b.gains[2]
    np.testing.assert_allclose(b.gains[:2], a.gains, rtol=1e-9)
    for name in (B5, B11):
        for key in ("X", "peak_travel"):
            assert getattr(b.scenarios[name], key) == pytest.approx(
                getattr(a.scenarios[name], key), rel=1e-6), (name, key)
    with pytest.raises(ValueError, match="more than"):
        embed_design(load_design("paper-C3fs"), SearchSpace(2))


def test_initial_designs_are_in_the_first_generation(baseline, fmus):
    d = load_design("paper-C2fs")
    result = tune(S2, workers=0, fmus=fmus, initial=[d], **{**RUN, "generations": 1})
    seeded = CandidateEvaluator(result.settings, fmus)
    ev = seeded.evaluate(embed_design(d, result.settings.space))
    seeded.close()
    assert result.best.cost <= ev.cost  # the seed was evaluated in generation 1
    assert result.metrics()["settings"] == baseline[0].metrics()["settings"]


# ------------------------------------------------------------------------ GA driver
@pytest.fixture(scope="module")
def baseline(fmus, tmp_path_factory):
    """The uninterrupted run, with a checkpoint."""
    ckpt = tmp_path_factory.mktemp("baseline") / "run.pkl"
    return tune(S2, workers=0, fmus=fmus, checkpoint=ckpt, **RUN), ckpt


def test_run_records_and_outputs(baseline, tmp_path):
    result, ckpt = baseline
    assert [r.generation for r in result.history] == [1, 2, 3]
    assert result.evaluations == 12 and result.history[-1].evaluations == 12
    costs = [r.best_cost for r in result.history]
    assert costs == sorted(costs, reverse=True)  # best so far never worsens
    assert result.best.cost == costs[-1] and result.design.gains == result.best.gains
    files = save_tuning(result, tmp_path)
    design = load_design(files.design)
    assert design.to_dict() == result.design.to_dict()
    metrics = json.loads(files.metrics.read_text())
    assert metrics["J"] == result.best.J and metrics["seed"] == 11
    best = result.best.scenarios
    assert metrics["X_5cm"] == best[B5].X and metrics["Z1_11cm"] == best[B11].peak_travel
    assert metrics["scenarios"][B11]["X"] == best[B11].X
    assert len(json.loads(files.history.read_text())) == 3
    assert files.plot.stat().st_size > 5_000
    assert len(load_checkpoint(ckpt)["history"]) == 3


def test_checkpoint_guards(baseline, fmus, tmp_path):
    _, ckpt = baseline
    with pytest.raises(TuningError, match="exists already"):
        tune(S2, workers=0, fmus=fmus, checkpoint=ckpt, **RUN)
    with pytest.raises(TuningError, match="population"):
        tune(S2, workers=0, fmus=fmus, checkpoint=ckpt, resume=True,
             **{**RUN, "population": 6})
    with pytest.raises(TuningError, match="seed"):
        tune(S2, workers=0, fmus=fmus, checkpoint=ckpt, resume=True, **{**RUN, "seed": 12})
    with pytest.raises(TuningError, match="scenarios"):
        tune(dataclasses.replace(S2, fitness=PaperFitness.with_small_bumps((0.01,))),
             workers=0, fmus=fmus, checkpoint=ckpt, resume=True, **RUN)
    with pytest.raises(TuningError, match="initial"):
        tune(S2, workers=0, fmus=fmus, checkpoint=ckpt, resume=True,
             initial=[load_design("paper-C2fs")], **RUN)
    with pytest.raises(TuningError, match="no checkpoint"):
        tune(S2, workers=0, fmus=fmus, checkpoint=tmp_path / "none.pkl", resume=True, **RUN)
    (tmp_path / "junk.pkl").write_bytes(b"not a pickle")
    with pytest.raises(TuningError, match="unreadable"):
        tune(S2, workers=0, fmus=fmus, checkpoint=tmp_path / "junk.pkl", resume=True, **RUN)


def test_resume_of_a_finished_run_evaluates_nothing(baseline, fmus):
    result, ckpt = baseline
    calls = []
    again = tune(S2, workers=0, fmus=fmus, checkpoint=ckpt, resume=True,
                 on_evaluation=lambda *a: calls.append(a), **RUN)
    assert calls == [] and again.best == result.best and again.history == result.history


class _Stop(Exception):
    pass


def test_interrupted_in_process_run_resumes_to_the_same_result(baseline, fmus, tmp_path):
    result, _ = baseline
    ckpt = tmp_path / "run.pkl"

    def stop_in_generation_2(done, total, ev, seen=[]):  # noqa: B006 - a counter
        seen.append(ev)
        if len(seen) == 6:  # the 2nd evaluation of generation 2
            raise _Stop

    with pytest.raises(_Stop):
        tune(S2, workers=0, fmus=fmus, checkpoint=ckpt, on_evaluation=stop_in_generation_2,
             **RUN)
    assert len(load_checkpoint(ckpt)["history"]) == 1
    resumed = tune(S2, workers=0, fmus=fmus, checkpoint=ckpt, resume=True, **RUN)
    assert resumed.resumed_from == 1
    assert resumed.design.to_dict() == result.design.to_dict()
    assert resumed.best == result.best
    assert [r.best_cost for r in resumed.history] == [r.best_cost for r in result.history]


def _cli(args, env, **kw):
    return [sys.executable, "-m", "fuzzyride.cli.main", *args], dict(env=env, **kw)


def _tune_args(out, population, generations, seed, workers):
    """A small ``fuzzyride tune`` run on the tests' short simulations."""
    return ["tune", "--rules", "2", "--population", str(population), "--generations",
            str(generations), "--seed", str(seed), "--workers", str(workers), "--stop-time",
            str(SHORT["stop_time"]), "--step", str(SHORT["step"]), "--out", str(out), "--quiet"]


def test_killed_cli_run_resumes_to_the_uninterrupted_result(baseline, cli_env, tmp_path,
                                                           sigkill_when):
    """SIGKILL during generation 2 of ``fuzzyride tune``, then ``--resume``: the same best
    design as the uninterrupted run with the same seed."""
    result, _ = baseline
    out = tmp_path / "run"
    ckpt = out / "checkpoint.pkl"
    args = _tune_args(out, population=4, generations=3, seed=11, workers=0)
    cmd, kw = _cli(args, cli_env)
    sigkill_when(cmd, kw["env"], ckpt)  # generation 1 done: generation 2 is being evaluated
    done = len(load_checkpoint(ckpt)["history"])
    assert 1 <= done < 3 and not (out / "best.toml").exists()
    cmd, kw = _cli([*args, "--resume", "--json"], cli_env)
    resumed = subprocess.run(cmd, capture_output=True, text=True, timeout=300, **kw)
    assert resumed.returncode == 0, resumed.stderr
    data = json.loads(resumed.stdout)
    assert data["resumed_from_generation"] == done
    assert data["J"] == result.best.J and data["x"] == list(result.best.x)
    assert load_design(out / "best.toml").to_dict() == result.design.to_dict()


def _cmdline(process, psutil) -> str:
    """The command line of a child, "" for one that ended meanwhile (a zombie not yet
    reaped, or gone)."""
    try:
        return " ".join(process.cmdline())
    except (psutil.ZombieProcess, psutil.NoSuchProcess):
        return ""


def test_workers_of_a_killed_run_do_not_outlive_it(cli_env, tmp_path):
    """SIGKILL of ``fuzzyride tune --workers 2``: no shutdown reaches the worker
    processes, which end by themselves once re-parented (no orphans left running)."""
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "run"
    args = _tune_args(out, population=8, generations=20, seed=3, workers=2)
    cmd, kw = _cli(args, cli_env)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, **kw)
    try:
        deadline = time.monotonic() + 120
        workers = []
        while len(workers) < 2:  # the two spawned workers (beside spawn's own helper)
            assert proc.poll() is None and time.monotonic() < deadline
            kids = psutil.Process(proc.pid).children(recursive=True)
            workers = [k for k in kids if "spawn_main" in _cmdline(k, psutil)]
            time.sleep(0.1)
        time.sleep(1.0)  # evaluating now
        proc.kill()
    finally:
        proc.wait(timeout=60)
    gone, alive = psutil.wait_procs(workers, timeout=15)
    for p in alive:
        p.kill()
    assert not alive, [p.pid for p in alive]


@pytest.mark.parametrize("args, message", [
    (["--rules", "1"], "rules"),
    (["--rules", "2", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not allowed"),
    (["--rules", "2", "--population", "1"], "population"),
    (["--rules", "2", "--resume"], "no checkpoint"),
    (["--rules", "2", "--rho-min", "10", "--rho-max", "5"], "rho-min"),
    (["--rules", "2", "--small-bumps", "0.005,0.2"], "small bump"),
    (["--rules", "2", "--initial", "paper-C3fs"], "more than"),
])
def test_tune_cli_refuses_bad_input(args, message, cli_env, tmp_path):
    cmd, kw = _cli(["tune", *args, "--out", str(tmp_path / "o"), "--quiet"], cli_env)
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, **kw)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert proc.stderr.count("\n") == 1  # one line, no traceback


def test_a_second_tune_into_a_folder_in_use_is_refused(cli_env, tmp_path):
    from fuzzyride.files import folder_lock

    out = tmp_path / "busy"
    with folder_lock(out):  # another run holds the folder
        cmd, kw = _cli(["tune", "--rules", "2", "--out", str(out), "--quiet"], cli_env)
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, **kw)
    assert proc.returncode == 2 and "is in use by another run" in proc.stderr, proc.stderr
    assert proc.stderr.count("\n") == 1
    assert list(out.iterdir()) == []  # released: the lock file is gone with the run
