"""``synthesize``: the GH2 gains of a design's rules and their bounds."""

from __future__ import annotations

import json

from .options import add_quarter_only, output_file


def cmd_synthesize(args) -> int:
    import dataclasses

    from fuzzyride.synthesis.design import load_design, synthesize_rule_gains
    from fuzzyride.synthesis.stability import common_lyapunov

    design = load_design(args.design)
    if args.common_q:
        design = dataclasses.replace(design, common_q=True)
    rules = synthesize_rule_gains(design)
    stab = common_lyapunov([r.K for r in rules])
    out = {
        "design": design.name,
        "gains": [[float(k) for k in r.K] for r in rules],
        "bounds": [r.bounds() for r in rules],
        "quadratically_stable": bool(stab.quadratically_stable),
        "readings": {"road_scale": design.road_scale, "rho_bounds": design.rho_bounds,
                     "common_q": design.common_q},
    }
    if args.out:
        design.with_gains([r.K for r in rules]).save(args.out)
    if args.json:
        print(json.dumps(out))
        return 0
    if design.description:
        print(f"about: {design.description}")
    print(f"design {design.name}: {design.rules} rules, road_scale {design.road_scale} m, "
          f"rho bounds the {'squared norm' if design.rho_bounds == 'squared' else 'norm'}"
          f"{', common Q' if design.common_q else ''}")
    print("rule   lam      rho        K1 [N/m]   K2 [N s/m]    K3 [N/m]   K4 [N s/m]"
          "       delta   |T_eF|^2")
    for i, (r, k) in enumerate(zip(rules, out["gains"], strict=True), start=1):
        print(f"{i:4d} {r.lam:6.4f} {r.rho:8.4g} " + " ".join(f"{x:12.5g}" for x in k)
              + f" {r.delta:11.5g} {r.h2_sq_eF:10.5g}")
    print(f"blend quadratically stable: {'yes' if stab.quadratically_stable else 'no'}")
    print("  (yes: one Lyapunov matrix serves every rule's closed loop, which proves the blend "
          "stable\n   for frozen memberships; no proves nothing either way - the test is "
          "sufficient, not\n   necessary. --common-q synthesizes gains that share one, at "
          "some cost in each rule's\n   optimum: docs/options.md)")
    return 0


def add_commands(sub) -> None:
    """Register ``synthesize``."""
    p = sub.add_parser("synthesize", help="GH2 gains of a design's rules and their bounds")
    p.add_argument("design", help="a design file or the name of a shipped design")
    p.add_argument("--common-q", action="store_true",
                   help="one Lyapunov matrix for all rules (certified blend)")
    p.add_argument("--out", type=output_file,
                   help="write the design with its gains to this file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_quarter_only(
        p, (
            "the GH2 gains are synthesized on the quarter car, one corner; the "
            "car runs a design's gains on every corner"))
    p.set_defaults(execute=cmd_synthesize)
