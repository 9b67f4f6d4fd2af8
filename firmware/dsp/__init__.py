"""Fixed-point filters of the firmware's sensor pipeline."""
