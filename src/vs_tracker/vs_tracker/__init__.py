"""Centroid extraction (pure) and the tracker node."""
