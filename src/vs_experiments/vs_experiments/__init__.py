"""Experiments without a graph: the offline rig and loop (the sim's physics, the tracker, the
controller and the actuator's safety in one process), bags of them, the paper reproduced claim
by claim, and the reports of recorded servo runs."""
