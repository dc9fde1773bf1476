"""Runs the FMUs: master loop, scenarios, metrics, CLI."""
