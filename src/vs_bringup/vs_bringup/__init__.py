"""The vs command, graph launcher, recorder node, parameter files."""
