"""Host tools behind the ``mrs`` command line."""
