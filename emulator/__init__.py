"""The emulated MTB MRS board: chip models, sensors and the plant simulator."""
