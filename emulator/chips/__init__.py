"""Chip-level models of the MTB MRS board's parts."""
