"""The firmware's version, as INFO reports it (PROTOCOL.md §4)."""
MAJOR, MINOR, PATCH = 0, 6, 0
NAME = "MTB MRS"
