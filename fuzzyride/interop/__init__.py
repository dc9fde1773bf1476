"""Interop: FMUs carrying a design, the SSP of the closed loop, foreign masters, reference
results in the FMI cross-check layout."""
