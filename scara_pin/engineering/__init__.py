"""The engineer's next questions, each on the floors below: the smallest motors for a
cycle (sizing), where the variant is the better machine (the design map), and the built
robot's inertial parameters from data (identification, then control with them)."""
