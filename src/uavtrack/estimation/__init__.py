"""Estimation: unknown-input (disturbance) estimators."""
