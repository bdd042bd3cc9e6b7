"""``uavtrack fly``: the nonlinear 6-DOF flight of the Ultrastick 25e through a flight plan.

See docs/theory/nonlinear-flight.md.
"""
