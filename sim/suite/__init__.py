"""The dm_control suite of the buses: Physics accessors, tasks, the episode loops and the trace."""
