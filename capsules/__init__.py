"""Capsule geometry shared by the planner (torch) and the robot side (numpy): the bounding capsule of a URDF
solid, and capsule-capsule distances written once against the operations numpy and torch share.

A leaf of the import graph: no project imports, no third-party imports, Python 3.8 source (the robot side's
distribution ships it).
"""
