"""The HAL's backends: the emulated board's devices and the serial link to a board in agent mode."""
