"""The readings of the GH2 problem that the paper leaves open (SPEC §10), in one place.

The evidence behind the defaults is docs/readings.md (benchmarks/readings_study.py): of
all readings tried, r in metres with rho bounding the norm itself reproduces the paper's
C2fs row (X(0,5) 0.449 against 0.426, a* 11.2 cm), and it is the reading of the paper's
own interpretation of the GH2 bound, max |F_cmd| <= ||r|| rho 13 000 N.
"""

DEFAULT_ROAD_SCALE = 1.0
"""Default road_scale [m]: r in metres, the SI unit the paper's model (1) states r in."""

RHO_BOUNDS = ("squared", "norm")
"""Accepted values of ``rho_bounds``: rho bounds ||T_eF||_2^2, or ||T_eF||_2 itself."""

DEFAULT_RHO_BOUNDS = "norm"
"""Default rho reading: rho bounds the norm (the reading that reproduces C2fs, above)."""
