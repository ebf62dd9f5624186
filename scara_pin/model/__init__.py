"""Robots as data: the parameter presets, the URDFs generated from them, the
Pinocchio-loaded :class:`~scara_pin.model.robot.Robot`, actuators, kinematics and the
study's frame mapping."""
