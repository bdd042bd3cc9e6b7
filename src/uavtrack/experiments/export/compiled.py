"""The C compiler and a compiled export module loaded with ``ctypes``."""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

from ..._types import FloatArray
from ...errors import InvalidValueError, MissingDependencyError

__all__ = ["STRICT_FLAGS", "CompiledController", "CompiledModule", "compile_module", "find_compiler"]

STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2")
"""Flags every generated file must compile under."""


def find_compiler() -> str | None:
    """The C compiler: ``$CC``, else ``cc``, ``gcc`` or ``clang`` on the ``PATH``; ``None`` when there is none."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def compile_module(folder: Path, prefix: str, target: Path, *, extra: tuple[str, ...] = ("-shared", "-fPIC")
                   ) -> Path:
    """Compile ``folder/PREFIX.c`` with :data:`STRICT_FLAGS` and ``extra`` into ``target``.

    Raises :class:`~uavtrack.errors.MissingDependencyError` without a compiler and
    :class:`~uavtrack.errors.InvalidValueError` with the compiler's first message when it fails.
    """
    compiler = find_compiler()
    if compiler is None:
        raise MissingDependencyError("no C compiler found (set CC or install cc)")
    sources = [str(folder / f"{prefix}.c")] if "-shared" in extra else [str(folder / f"{prefix}_demo.c"),
                                                                         str(folder / f"{prefix}.c")]
    completed = subprocess.run([compiler, *STRICT_FLAGS, *extra, *sources, "-o", str(target)],
                               capture_output=True, text=True, check=False, timeout=120)
    if completed.returncode != 0:
        first = (completed.stderr.strip().splitlines() or ["(no message)"])[0]
        raise InvalidValueError(f"{folder}: the C code does not compile: {first}")
    return target


class CompiledModule:
    """``PREFIX_init`` and ``PREFIX_step`` of a shared library, on NumPy arrays (one system, not a batch)."""

    def __init__(self, library: Path, prefix: str, *, precision: str, n_memory: int, n_measured: int,
                 n_reference: int, n_command: int) -> None:
        self.lib = ctypes.CDLL(str(library))
        self.ctype = ctypes.c_double if precision == "double" else ctypes.c_float
        self.dtype = np.float64 if precision == "double" else np.float32
        self.sizes = (n_memory, n_measured, n_reference, n_command)
        pointer = np.ctypeslib.ndpointer(dtype=self.dtype, flags="C_CONTIGUOUS")
        self._init = getattr(self.lib, f"{prefix}_init")
        self._init.argtypes, self._init.restype = [pointer, pointer, pointer], None
        self._step = getattr(self.lib, f"{prefix}_step")
        self._step.argtypes, self._step.restype = [pointer] * 5, None
        self.memory = np.zeros(n_memory, dtype=self.dtype)

    def init(self, y: FloatArray, r_now: FloatArray) -> FloatArray:
        """``PREFIX_init``: the start memory (also kept as :attr:`memory`)."""
        self._init(self.memory, np.ascontiguousarray(y, dtype=self.dtype), np.ascontiguousarray(r_now, self.dtype))
        return self.memory.astype(float)

    def run(self, y: FloatArray, r_now: FloatArray, r_next: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``PREFIX_step`` over ``T`` samples from :attr:`memory`: commands ``(T, m)`` and the memory before each
        sample ``(T, n_c)``, as float64."""
        y, r_now, r_next = (np.ascontiguousarray(a, dtype=self.dtype) for a in (y, r_now, r_next))
        steps = y.shape[0]
        commands = np.empty((steps, self.sizes[3]), dtype=self.dtype)
        memories = np.empty((steps, self.sizes[0]))
        u = np.empty(self.sizes[3], dtype=self.dtype)
        for k in range(steps):
            memories[k] = self.memory
            self._step(self.memory, y[k], r_now[k], r_next[k], u)
            commands[k] = u
        return commands.astype(float), memories

    def reset(self) -> None:
        """Zero memory (the Python controller's ``initial_memory``)."""
        self.memory[:] = 0.0


class CompiledController:
    """A :class:`CompiledModule` on the controller protocol, so that ``uavtrack.sim.simulate`` can fly it.

    ``step`` copies each batch member's memory into the C struct, calls ``PREFIX_step`` and returns the new
    memory: the loop closed on the C code, sample by sample, in the precision of the module.
    """

    def __init__(self, module: CompiledModule, name: str = "c-export") -> None:
        self.module = module
        self.name = name

    @property
    def state_dim(self) -> int:
        """The module's memory size."""
        return self.module.sizes[0]

    def initial_memory(self, batch_shape: tuple[int, ...] = ()) -> FloatArray:
        """Zero memory, as the Python controllers start."""
        return np.zeros((*batch_shape, self.module.sizes[0]))

    def step(self, memory: FloatArray, measurement: FloatArray, ref_now: FloatArray, ref_next: FloatArray
             ) -> tuple[FloatArray, FloatArray]:
        """One sample of every batch member through the compiled step."""
        module = self.module
        memory = np.asarray(memory, dtype=float)
        flat_memory = memory.reshape(-1, module.sizes[0])
        flat_y = np.broadcast_to(measurement, (*memory.shape[:-1], module.sizes[1])).reshape(-1, module.sizes[1])
        u = np.empty((flat_memory.shape[0], module.sizes[3]))
        next_memory = np.empty_like(flat_memory)
        r_now = np.ascontiguousarray(ref_now, dtype=module.dtype)
        r_next = np.ascontiguousarray(ref_next, dtype=module.dtype)
        out = np.empty(module.sizes[3], dtype=module.dtype)
        for i in range(flat_memory.shape[0]):
            state = np.ascontiguousarray(flat_memory[i], dtype=module.dtype)
            module._step(state, np.ascontiguousarray(flat_y[i], dtype=module.dtype), r_now, r_next, out)
            u[i], next_memory[i] = out, state
        return u.reshape(*memory.shape[:-1], -1), next_memory.reshape(memory.shape)
