"""The reproduction pipeline on a tiny grid: files written, values consistent."""

import json

import pytest

from fuzzyride.cosim.monolithic import simulate_monolithic
from fuzzyride.cosim.scenarios import A_STAR_TOL, BumpRunner
from fuzzyride.paper.reproduce import reproduce
from fuzzyride.synthesis.design import resolve_design


def test_reproduce_writes_report_results_and_figures(tmp_path, fmus):
    res = reproduce(tmp_path, designs=("paper-C2fs",), amplitudes=[0.02, 0.05, 0.11],
                    stop_time=1.2, common_q=False, linear=True, readings=False, tuned=())
    data = json.loads((tmp_path / "results.json").read_text())
    assert set(data) == {"passive", "paper-C2fs", "linear-comfort", "linear-travel"}
    c2 = data["paper-C2fs"]
    assert c2["paper_X_0_5"] == 0.426  # the paper's Table (SPEC §9), not our constant
    assert c2["X_0_5"] == max(x for a, x in zip(c2["curve"]["amplitude"], c2["curve"]["X"],
                                                strict=True) if a <= 0.05)
    assert res["designs"]["paper-C2fs"]["a_star"] == c2["a_star"]
    # independent of the pipeline: X at 5 cm from the monolithic scipy reference of the same
    # equations (0.2 % from the co-simulation, tests/cosim/test_closed_loop.py) ...
    design = resolve_design("paper-C2fs")
    x5 = (simulate_monolithic(design, 0.05, stop_time=1.2).peak_body_acc
          / simulate_monolithic(None, 0.05, stop_time=1.2).peak_body_acc)
    row = c2["curve"]["amplitude"].index(0.05)
    assert c2["curve"]["X"][row] == pytest.approx(x5, rel=0.005)
    # ... and a* by its definition (the bracket's lower end, within A_STAR_TOL = 0.05 mm
    # of the threshold): a bump of a* stays off the stop, one A_STAR_TOL higher reaches it
    with BumpRunner(design, fmus=fmus, stop_time=1.2) as runner:
        assert not runner.run(c2["a_star"]).limit_hit
        assert runner.run(c2["a_star"] + A_STAR_TOL).limit_hit
    report = (tmp_path / "report.md").read_text()
    assert "| paper-C2fs | paper |" in report and "0.426" in report
    for fig in ("fig05_memberships.png", "fig06_paper-C2fs_11cm.png",
                "fig07_paper-C2fs_5cm.png", "fig12_amplification.png"):
        assert (tmp_path / fig).stat().st_size > 10_000
        assert fig in report


def test_report_includes_the_readings_table():
    from fuzzyride.paper.reproduce import report_markdown

    results = {"step": 5e-5, "stop_time": 1.5, "open_loop": {"a_star": 0.0936},
               "designs": {}, "readings": {"amplitudes": [0.01, 0.05],
                                           "table": "| reading | x |\n|---|---|"}}
    text = report_markdown(results)
    assert "## The open readings" in text and "| reading | x |" in text and "1, 5 cm" in text
