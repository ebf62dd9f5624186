"""Measures of a run: tracking, torque, contour and chattering metrics, and the result
tables of the study's layout."""
