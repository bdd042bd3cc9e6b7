"""``uavtrack identify``: a lateral model from a flight log (docs/theory/identification.md)."""
