"""Design of a controller for a robot: the gain rule and the closed-loop stability of the
sampled loop."""
