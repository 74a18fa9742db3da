"""Pictures: debug images (numpy only) and plots (matplotlib, the optional ``viz`` extra,
imported lazily inside the plotting functions)."""
