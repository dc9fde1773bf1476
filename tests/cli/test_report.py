"""``fuzzyride report``: the page is built in a temporary folder, every figure it links
exists, Markdown and HTML say the same, and its numbers agree with independent values."""

import html.parser
import json
import re

import pytest

from .test_cli import run


class _Links(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.tags = [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        if tag == "img":
            self.images.append(dict(attrs)["src"])


def test_a_quick_report_of_a_tuned_design(cli_env, tmp_path):
    """tuned-m3, --quick: report.md and report.html link the same five figures, all
    present; the payload rows give the passive a* of SPEC §11's independent linear
    estimate (9.63 cm at 250 kg, 9.09 cm at 350 kg) within 0.5 mm and tuned-m3's drop
    of a* at 350 kg (10.46 cm, measured for the robustness issue); the JSON holds the
    design's gains."""
    out = tmp_path / "rep"
    proc = run(["report", "tuned-m3", "--quick", "--out", str(out), "--quiet"], cli_env,
               check=True)
    assert proc.stdout.split() == [str(out / "report.md"), str(out / "report.html")]
    md = (out / "report.md").read_text()
    md_images = re.findall(r"!\[[^]]*\]\(([^)]+)\)", md)
    parser = _Links()
    parser.feed((out / "report.html").read_text())
    assert sorted(md_images) == sorted(parser.images) and len(md_images) == 4
    for name in md_images:
        assert (out / name).stat().st_size > 10_000, name
    assert {"table", "h2", "figure", "pre"} <= set(parser.tags)
    data = json.loads((out / "report.json").read_text())
    assert data["design"]["name"] == "tuned-m3" and len(data["design"]["gains"]) == 3
    payload = {row["plant"]["Mb"]: row for row in data["payload"]}
    assert payload[250.0]["passive_a_star"] == pytest.approx(0.0963, abs=5e-4)
    assert payload[350.0]["passive_a_star"] == pytest.approx(0.0909, abs=5e-4)
    assert payload[350.0]["a_star"] == pytest.approx(0.1046, abs=5e-4)
    assert "## Rules and gains" in md and "| 3 |" in md
    assert "fuzzyride report tuned-m3 --quick" in md


def test_report_of_an_unknown_design_is_one_line_exit_2(cli_env, tmp_path):
    out = run(["report", "no-such-design", "--out", str(tmp_path / "r")], cli_env)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1


def test_the_payload_commands_give_the_payload_rows():
    """The report's payload rows at 250, 290 and 350 kg are no grid of robust (a grid of 3
    gives 300 kg): one study per mass; 250 and 350 kg (--quick) one grid study. Each
    command's variants are the rows' masses (RobustSettings.variants, robust's own)."""
    import shlex

    from fuzzyride.report import robust_commands
    from fuzzyride.tuning.robust import RobustSettings

    def variants(command: str) -> list[float]:
        words = shlex.split(command)
        lo, hi = words[words.index("--vary") + 1].split("=")[1].split(":")
        grid = int(words[words.index("--grid") + 1])
        return [v["Mb"] for v in RobustSettings(design="paper-C2fs", grid=grid, vary={
            "Mb": (float(lo), float(hi))}).variants()]

    for masses, count in (((250.0, 290.0, 350.0), 3), ((250.0, 350.0), 1),
                          ((250.0, 300.0, 350.0), 1)):
        commands = robust_commands("fuzzyride robust --design x", "Mb", masses, "", "p")
        assert len(commands) == count
        assert [m for c in commands for m in variants(c)] == list(masses)
