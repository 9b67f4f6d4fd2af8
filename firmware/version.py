"""The firmware's version, as INFO reports it (docs/protocol.md §4)."""
MAJOR, MINOR, PATCH = 0, 7, 0
NAME = "MTB MRS"
