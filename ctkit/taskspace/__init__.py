"""Task space: frame tasks, inverse kinematics, damped inverses, SO(3), contact.

Modules: task, ik, pinv, so3, contact.
"""
