"""Motions in time: task- and joint-space trajectories, time-optimal timing under the
actuators' limits (TOPP-RA), and the standard pick-and-place cycle."""
