"""Road profiles: the step and the bump (base), sines, chirps, bump trains and CSV (profiles), ISO 8608."""
