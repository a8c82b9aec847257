"""MJCF models of the quarter bus and the code that compiles them with given parameters."""
