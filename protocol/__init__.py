"""MTB MRS serial protocol v1 (see PROTOCOL.md in the shared design folder)."""
