"""Rigid-body dynamics of a robot: M, C, G and their relatives on Pinocchio, the compiled
chain and its generated code, friction, the study's published closed forms, the plants the
engine integrates, and joint-space and workspace scans."""
