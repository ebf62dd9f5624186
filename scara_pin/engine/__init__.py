"""The one fixed-step engine: compiled kernels, ROS2 and RK4 steps, the integrators'
stability checks and the reference table the steps read."""
