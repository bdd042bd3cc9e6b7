"""``uavtrack export``: write a controller as a C99 module, and check an exported folder (docs/theory/c-export.md).

- :mod:`.compiled`: the C compiler and a ``ctypes`` wrapper of a compiled module;
- :mod:`.job`: what the command does (design, linear form, files, ``meta.json``; the comparison with Python).
"""

from .compiled import CompiledController, CompiledModule, compile_module, find_compiler
from .job import ExportResult, check_export, compare_with_python, export_controller

__all__ = ["CompiledController", "CompiledModule",
           "ExportResult", "check_export", "compare_with_python", "compile_module",
           "export_controller", "find_compiler"]
