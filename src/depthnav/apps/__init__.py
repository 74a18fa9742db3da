"""Compositions of the library over recorded data and experiments (bag -> map, ...)."""
