"""Synthetic sensor logs for the attitude filters (docs/theory/attitude-filters.md, logs).

- :mod:`.kinematic_profiles`: kinematic flight profiles (speed, attitude, throttle on a time grid);
- :mod:`.kinematic_flight`: :func:`~.kinematic_flight.generate_log`, ideal and noisy sensor logs of a profile;
- :mod:`.flight_log`: :func:`~.flight_log.sensor_log`, the sensor log of a 6-DOF flight record.
"""
