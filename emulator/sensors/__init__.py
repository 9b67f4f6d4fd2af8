"""Sensors of the MTB MRS board: the MEMSIC accelerometers at the four sites."""
