"""The seven comparison controllers of thesis Sections 2.5 and 3.4 (docs/theory/baseline-controllers.md)."""
