"""Scalar numerics for compiled loops: vectorisable sin/cos, counter-based random numbers."""
