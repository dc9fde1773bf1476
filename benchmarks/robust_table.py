"""The robustness table of docs/robust.md: each design over Mb 250-350 kg and Kt -10 % to
+10 % (a 3 x 3 grid) by ``fuzzyride robust`` at its defaults.

    python benchmarks/robust_table.py [DESIGN ...] [--workers 2]
                                      [--out benchmarks/results/robust]

Writes each study as OUT/<design>.json (the study.json of ``fuzzyride robust``) and
prints the Markdown table; a design whose JSON exists already is read, not run again
(remove it to run it again).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DESIGNS = ("paper-C2fs", "paper-C3fs", "paper-C4fs", "tuned-m2", "tuned-m3", "tuned-m4",
           "robust-m2", "robust-m3")
VARY = ("--vary", "Mb=250:350", "--vary", "Kt=-10%:+10%", "--grid", "3")


def study(design: str, workers: int, out: Path) -> dict:
    path = out / f"{design}.json"
    if not path.exists():
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "fuzzyride.cli.main", "robust", "--design",
                            design, *VARY, "--workers", str(workers), "--out", tmp,
                            "--json"], check=True, stdout=subprocess.DEVNULL)
            doc = json.loads((Path(tmp) / "study.json").read_text())
            doc["wall_seconds"] = time.perf_counter() - t0
        out.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(doc, indent=1) + "\n")
    return json.loads(path.read_text())


def row(design: str, doc: dict) -> str:
    s = doc["summary"]

    def mmm(key, scale=1.0, fmt=".3f"):
        v = s[key]
        return " / ".join(format(scale * v[k], fmt) for k in ("min", "median", "max"))

    worst = s["a_star"]["worst_plant"]
    at = ", ".join(f"{k} {v / 1000:g}k" if k == "Kt" else f"{k} {v:g}" for k, v in worst.items())
    mid = s["X_max_mid"]
    wall = doc.get("wall_seconds")
    return (f"| {design} | {mmm('X_0_5')} | {mid['median']:.2f} / {mid['max']:.2f} | "
            f"{mmm('a_star', 100.0, '.2f')} | {at} | "
            f"{100 * s['stop_hit_fraction_11cm']:.0f} % | "
            f"{'-' if wall is None else f'{wall:.0f}'} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("designs", nargs="*", default=list(DESIGNS))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path,
                    default=Path(__file__).parent / "results" / "robust")
    args = ap.parse_args(argv)
    print("| design | X(0,5) min / median / max | largest X, 5 cm..passive a* (median / max) "
          "| a* [cm] min / median / max | worst a* at | hit the stop at 11 cm | study [s] |")
    print("|---|---|---|---|---|---|---|")
    for design in args.designs:
        print(row(design, study(design, args.workers, args.out)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
