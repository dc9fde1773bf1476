"""GA tuning: search space, evaluation over named scenarios, fitness, executors, GA driver,
checkpoints and the files a run leaves."""
