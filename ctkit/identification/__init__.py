"""Identification: regressor, inertial parameter sets, adaptation laws, model estimates.

Modules: regressor, parameters, adaptation, estimate.
"""
