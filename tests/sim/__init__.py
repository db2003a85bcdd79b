"""Tests of the terrain-run simulator (convexterrain.sim)."""
