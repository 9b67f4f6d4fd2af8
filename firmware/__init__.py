"""Integer-only firmware of the MTB MRS board (written against ``hal`` only)."""
