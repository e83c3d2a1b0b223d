"""Identification: the Slotine–Li regressor (regressor), inertial parameter sets (parameters),
adaptation laws (adaptation) and model estimates (estimate)."""
