"""Simulated camera-and-motor rig: continuous-time motion, exposure-integrated rendering, encoder, switchable effects."""
