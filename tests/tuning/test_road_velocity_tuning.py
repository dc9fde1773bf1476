"""Tuning the road-velocity family (issue 26, SPEC §13; docs/road_velocity.md, "Tuning the
family"): the search space with mu genes, the candidates' formulation and wiring, a tiny GA
run with real FMUs whose J is recomputed independently, and a checkpoint of one family
refused to a run of the other.

The runs use the GA tests' tiny budget and short simulations (tests/tuning/test_ga.py):
horizon 1.0 s, communication step 2e-4 s, population 4, here 2 generations.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from fuzzyride.cli.main import build_parser
from fuzzyride.cli.tuning import family_of
from fuzzyride.cosim.scenarios import BumpRunner
from fuzzyride.errors import TuningError
from fuzzyride.synthesis.design import Design, load_design, synthesize_design
from fuzzyride.tuning.checkpoint import load_checkpoint
from fuzzyride.tuning.driver import tune
from fuzzyride.tuning.evaluation import TuningSettings, open_loop_peaks
from fuzzyride.tuning.family import family_base
from fuzzyride.tuning.fitness import fitness
from fuzzyride.tuning.outputs import save_tuning
from fuzzyride.tuning.space import (
    MU_RANGE,
    ROAD_VELOCITY_RHO_RANGE,
    SearchSpace,
    embed_design,
)

Z = 0.08
SHORT = {"stop_time": 1.0, "step": 2e-4}
RV = family_base(None, "road-velocity")  # defaults' readings, class C at 20 m/s
SPACE = SearchSpace(2, rho_min=ROAD_VELOCITY_RHO_RANGE[0], rho_max=ROAD_VELOCITY_RHO_RANGE[1],
                    mu_range=MU_RANGE)
#: a 2-rule design of the family that stays off the stop at 11 cm in the short runs (cost
#: 7.05e5, all J1), so the best of a run is off the stop too (J3 = 1e6 there)
WARM = Design(name="warm", c=(0.02,), d=(0.05,), lam=(1.0, 0.0), rho=(0.008, 0.02),
              mu=(0.2, 0.0), disturbance="road-velocity")


# ------------------------------------------------------------------ the space (unit)
def test_the_mu_genes_follow_the_papers_genes():
    paper = SearchSpace(3)
    s = SearchSpace(3, mu_range=(0.0, 1.0))
    assert s.n_var == paper.n_var + 3 and s.names[:paper.n_var] == paper.names
    assert s.names[paper.n_var:] == ("mu1", "mu2", "mu3")
    np.testing.assert_array_equal(s.xl[paper.n_var:], [0.0] * 3)
    np.testing.assert_array_equal(s.xu[paper.n_var:], [1.0] * 3)
    assert "mu_range" not in paper.to_dict() and s.to_dict()["mu_range"] == [0.0, 1.0]
    assert paper.decode_mu(paper.xl) is None
    rng = np.random.default_rng(0)
    for _ in range(50):
        x = s.xl + (s.xu - s.xl) * rng.random(s.n_var)
        c, d, lam, rho = s.decode(x)
        assert (c, d, lam) == paper.decode(x[:paper.n_var])[:3] and len(rho) == 3
        np.testing.assert_allclose(s.encode(c, d, lam, rho, s.decode_mu(x)), x, rtol=1e-9,
                                   atol=1e-12)


def test_bad_spaces_and_mismatched_families_are_refused():
    for mu_range in ((1.0, 0.5), (-0.1, 1.0), (0.0, float("inf"))):
        with pytest.raises(ValueError, match="mu range"):
            SearchSpace(2, mu_range=mu_range)
    with pytest.raises(ValueError, match="need 2 mu"):
        SPACE.encode((0.01,), (0.02,), (1, 0), (0.1, 0.1))
    with pytest.raises(ValueError, match="family"):
        embed_design(load_design("paper-C2fs"), SPACE)
    with pytest.raises(ValueError, match="family"):
        embed_design(WARM, SearchSpace(2, rho_min=1e-3))
    with pytest.raises(ValueError, match="mu genes"):
        TuningSettings(space=SearchSpace(2), base=RV, **SHORT)
    with pytest.raises(ValueError, match="road-velocity family"):
        TuningSettings(space=SPACE, **SHORT)


def test_the_family_of_the_command_line():
    parse = build_parser().parse_args
    base, space = family_of(parse(["tune", "--rules", "3", "--out", "o"]))
    assert base is None and space == SearchSpace(3)  # the paper's, as before
    base, space = family_of(parse(["tune", "--rules", "3", "--out", "o", "--disturbance",
                                   "road-velocity", "--road-class", "d",
                                   "--synthesis-speed", "25", "--base", "paper-C2fs"]))
    assert (base.disturbance, base.road_class, base.speed) == ("road-velocity", "D", 25.0)
    assert base.inner == load_design("paper-C2fs").inner and base.mu is None
    assert space == SearchSpace(3, rho_min=1e-3, rho_max=1.0, mu_range=MU_RANGE)
    rv_file = family_of(parse(["tune", "--rules", "2", "--out", "o", "--rho-max", "0.5",
                               "--disturbance", "road-velocity"]))[1]
    assert (rv_file.rho_min, rv_file.rho_max) == (1e-3, 0.5)


def test_the_command_line_refuses_a_road_without_the_family(cli_env, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "fuzzyride.cli.main", "tune", "--rules", "2",
                           "--road-class", "C", "--out", str(tmp_path / "o")], env=cli_env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0 and "--disturbance road-velocity" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


# -------------------------------------------------------------- real FMUs: a GA run
@pytest.fixture(scope="module")
def run(fmus, tmp_path_factory):
    """A tiny GA run of the family (a warm start among the first generation), its files."""
    out = tmp_path_factory.mktemp("rv-tune")
    settings = TuningSettings(space=SPACE, base=RV, **SHORT)
    result = tune(settings, population=4, generations=2, seed=5, workers=0, fmus=fmus,
                  initial=[WARM], checkpoint=out / "checkpoint.pkl")
    return result, save_tuning(result, out), out / "checkpoint.pkl"


def test_a_tiny_run_tunes_the_family(run):
    result, files, _ = run
    assert len(result.history) == 2 and result.best.ok
    best = load_design(files.design)
    assert best.disturbance == "road-velocity" and (best.road_class, best.speed) == ("C", 20.0)
    assert best.mu is not None and len(best.mu) == 2
    assert all(MU_RANGE[0] <= v <= MU_RANGE[1] for v in best.mu)
    assert all(ROAD_VELOCITY_RHO_RANGE[0] <= r <= ROAD_VELOCITY_RHO_RANGE[1] for r in best.rho)
    assert best.mu == SPACE.decode_mu(result.best.x)
    # the candidate's controller reads the tire deflection as z3
    assert best.controller_z3 == "tire_deflection"
    assert best.controller_start_values()["z3_source"] == 1
    assert result.metrics()["x_names"][-2:] == ["mu1", "mu2"]


def test_the_tuners_J_is_recomputed_independently(run, fmus):
    """The design of the best candidate's genes, built by hand, synthesized by
    synthesize_design (the design's own formulation and mu) and run by a BumpRunner, has
    the tuner's J to 1e-9."""
    result, _, _ = run
    ev = result.best
    c, d, lam, rho = SPACE.decode(ev.x)
    mu = tuple(float(v) for v in ev.x[-2:])
    design = synthesize_design(Design(name="by-hand", c=c, d=d, lam=lam, rho=rho, mu=mu,
                                      disturbance="road-velocity", road_class="C",
                                      speed=20.0))
    np.testing.assert_allclose(design.gains, ev.gains, rtol=1e-12)
    assert design.controller_start_values()["z3_source"] == 1
    p5, p11 = open_loop_peaks(fmus, **SHORT)
    with BumpRunner(design, fmus=fmus, **SHORT) as r:
        r5, r11 = r.run(0.05), r.run(0.11)
    J = fitness(r5.peak_body_acc / p5, r11.peak_body_acc / p11, r11.peak_travel, Z)
    assert J == pytest.approx(ev.J, rel=1e-9)
    assert ev.terms[2] == 0.0 and not r11.limit_hit  # off the stop: J all J1 + J2


def test_resuming_with_another_family_is_refused(run, fmus):
    _, _, ckpt = run
    assert load_checkpoint(ckpt)["settings"].formulation.road_velocity
    paper = TuningSettings(space=SearchSpace(2), **SHORT)
    with pytest.raises(TuningError, match="another design family: road-velocity, class C at "
                                          "20 m/s there, road here") as exc:
        tune(paper, population=4, generations=3, workers=0, fmus=fmus, checkpoint=ckpt,
             resume=True)
    assert "\n" not in str(exc.value)
    other_road = TuningSettings(space=SPACE, base=family_base(RV, None, "D"), **SHORT)
    with pytest.raises(TuningError, match="class C at 20 m/s there, road-velocity, class D"):
        tune(other_road, population=4, generations=3, workers=0, fmus=fmus, checkpoint=ckpt,
             resume=True)


def test_tune_pareto_of_the_family_on_the_command_line(cli_env, tmp_path):
    """``tune --disturbance road-velocity --pareto``: the front's members are designs of the
    family, paper-C2fs is evaluated as itself beside them, and resuming the run as the
    paper's family is refused in one line."""
    warm = WARM.save(tmp_path / "warm.toml")
    out = tmp_path / "run"
    common = ["tune", "--rules", "2", "--population", "4", "--seed", "3", "--workers", "0",
              "--stop-time", "1.0", "--step", "2e-4", "--quiet", "--out", str(out)]
    cmd = [sys.executable, "-m", "fuzzyride.cli.main", *common]
    proc = subprocess.run([*cmd, "--generations", "1", "--disturbance", "road-velocity",
                           "--pareto", "X_0_5,tire_load", "--initial", str(warm), "--json"],
                          env=cli_env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads(proc.stdout)
    assert metrics["x_names"][-2:] == ["mu1", "mu2"] and metrics["front_size"] >= 1
    front = json.loads((out / "front.json").read_text())
    assert set(front["references"]) == {"paper-C2fs"}
    for member in front["members"]:
        syn = member["design"]["synthesis"]
        assert syn["disturbance"] == "road-velocity" and len(syn["mu"]) == 2
    best = load_design(out / "best.toml")
    assert best.formulation.road_velocity and best.controller_start_values()["z3_source"] == 1
    again = subprocess.run([*cmd, "--generations", "2", "--pareto", "X_0_5,tire_load",
                            "--resume"], env=cli_env, capture_output=True, text=True,
                           timeout=120)
    assert again.returncode != 0
    errors = [ln for ln in again.stderr.splitlines() if "warning: step" not in ln]
    assert len(errors) == 1 and errors[0].endswith(
        "another design family: road-velocity, class C at 20 m/s there, road here")
