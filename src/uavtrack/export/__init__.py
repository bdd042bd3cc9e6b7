"""C99 code of a designed controller (docs/theory/c-export.md).

- :mod:`.steady`: the bumpless start, the controller's own steady state at an operating point;
- :mod:`.c_code`: the text of the generated ``NAME.h``, ``NAME.c`` and ``NAME_demo.c`` (strings only);
- :mod:`.float_bound`: a bound on the difference between the single-precision C and the Python controller.

Nothing here touches files or runs a compiler; :mod:`uavtrack.experiments.export` does.
"""
