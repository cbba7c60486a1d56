"""Running a model: the driver, writers, checkpoints, probes and progress."""
