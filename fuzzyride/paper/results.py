"""The paper's reported results (D'Amato & Viassolo 2000, Section 6), once.

X(0,5): the largest closed/open-loop peak-acceleration ratio over bumps 0 < a <= 5 cm;
a*: the largest bump [m] that does not hit the rattle-space limit (the paper reports
">= 11 cm" for its three designs and 9.3 cm for the passive suspension).
"""

from __future__ import annotations

#: X(0,5) (1) and the lower bound of a* [m] of each of the paper's designs.
PAPER_RESULTS: dict[str, dict[str, float]] = {
    "paper-C2fs": {"X_0_5": 0.426, "a_star_at_least": 0.11},
    "paper-C3fs": {"X_0_5": 0.520, "a_star_at_least": 0.11},
    "paper-C4fs": {"X_0_5": 0.397, "a_star_at_least": 0.11},
}
#: a* of the passive suspension [m] as the paper reports it (9.3 cm).
PAPER_OPEN_LOOP_A_STAR = 0.093
#: The paper's designs, in the paper's order.
PAPER_DESIGNS = tuple(PAPER_RESULTS)
