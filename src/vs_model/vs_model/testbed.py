"""The test bed's constants, one table for the simulator, the controller's defaults and the
command line: where the paper gives none, its test bed's."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TestBed:
    """K_I in pixels per rad, K_M in rad/s per unit command, the encoder's counts per
    revolution (500 pulses read x4)."""

    interaction_gain: float = 100.0
    motor_velocity_gain: float = 1.0
    encoder_counts: int = 2000


TESTBED = TestBed()
