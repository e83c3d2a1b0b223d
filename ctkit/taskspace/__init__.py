"""Task space: frame tasks (task), inverse kinematics (ik), damped inverses (pinv), SO(3) (so3),
and contact with the environment (contact)."""
