"""Device interfaces of the MTB MRS board (imports nothing of the project)."""
