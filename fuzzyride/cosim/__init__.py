"""Runs the FMUs and nothing else: instances and the fast FMI path, the master loop for a
plant and k controllers, the vehicles (the quarter car, the car), the bump runner,
scenarios and sweeps, roads, rides, comfort, the monolithic references."""
