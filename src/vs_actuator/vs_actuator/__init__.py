"""The hardware boundary: limits, watchdog, drivers; actuator node."""
