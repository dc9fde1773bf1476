"""The reproduction pipeline on a tiny grid: files written, values consistent."""

import json

from fuzzyride.paper.reproduce import reproduce
from fuzzyride.paper.results import PAPER_RESULTS


def test_reproduce_writes_report_results_and_figures(tmp_path, fmus):
    res = reproduce(tmp_path, designs=("paper-C2fs",), amplitudes=[0.02, 0.05, 0.11],
                    stop_time=1.2, common_q=False, linear=True, readings=False, tuned=())
    data = json.loads((tmp_path / "results.json").read_text())
    assert set(data) == {"passive", "paper-C2fs", "linear-comfort", "linear-travel"}
    c2 = data["paper-C2fs"]
    assert c2["paper_X_0_5"] == PAPER_RESULTS["paper-C2fs"]["X_0_5"]
    assert 0 < c2["X_0_5"] < 2 and 0.05 < c2["a_star"] < 0.2
    assert c2["X_0_5"] == max(x for a, x in zip(c2["curve"]["amplitude"], c2["curve"]["X"],
                                                strict=True) if a <= 0.05)
    assert res["designs"]["paper-C2fs"]["a_star"] == c2["a_star"]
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
