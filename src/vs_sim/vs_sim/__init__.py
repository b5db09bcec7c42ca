"""Simulated camera-and-motor rig with exposure-integrated rendering and switchable effects."""
