"""What runs inside the FMUs: parameters, plant dynamics, control law, slave adapters, build.

Every module here except ``build`` and the slaves depends on the standard library only,
because it is copied into the FMUs' resources.
"""
