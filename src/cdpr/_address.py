"""Kernels that call a big kernel through its address instead of linking its code in.

numba compiles a kernel with the code of every kernel it calls linked into it, and
optimises and emits that whole tree again for each kernel that contains it: a deep tree
(the fused closed loop contains the controller step, which contains LBSC, which contains
the matrix pencil ...) is compiled once per level.  A kernel that loops over a big kernel
(the fused loop over the controller step and the plant, a workspace batch over its
per-pose kernel) takes that kernel as an argument instead, typed as a first-class
function, and calls it through its compiled address: compiling the loop is then
compiling the loop alone (docs/architecture.md, "Compile time").

The call through the address costs nothing measurable per step, but handing the kernels
over from Python costs about 0.1 ms a call for kernels that take a robot model (numba
looks their addresses up by signature): this is for kernels that Python calls once per
chunk, never once per step.
"""

from __future__ import annotations

import threading
from typing import Any, Callable

from numba import njit, typeof, types

__all__ = ["AddressCalls", "VEC", "MAT", "TENSOR3"]

#: the numba types of the arrays kernels pass each other (one dtype and layout per argument)
VEC = types.float64[::1]
MAT = types.float64[:, ::1]
TENSOR3 = types.float64[:, :, ::1]


class AddressCalls:
    """``impl(*kernels, *args)``, compiled for the types of ``args``, with the kernels
    passed by address.

    ``callees``: ``(kernel, argument_types)`` pairs in the order of ``impl``'s leading
    arguments; ``argument_types(*args)`` gives the numba types the kernel is called with
    inside ``impl`` (a kernel's arguments have one dtype and layout, so these are the same
    for every robot).  ``options`` go to ``numba.njit`` (``nogil``; ``cache`` defaults to
    True: the loop is cached on disk like every kernel).  Calling the object runs the
    compiled loop: ``loop(*args)``.
    """

    def __init__(self, impl: Callable[..., Any], *callees: tuple[Any, Callable[..., tuple]], **options: Any) -> None:
        self.impl = impl
        self.__doc__ = impl.__doc__
        self.__name__ = impl.__name__
        self._callees = callees
        self._kernels = tuple(k for k, _ in callees)
        self._options = {"cache": True, **options}
        self._compiled: dict[tuple, Any] = {}
        self._lock = threading.Lock()  # batches start on several threads at once: compile once

    def __call__(self, *args: Any) -> Any:
        for loop in list(self._compiled.values()):  # almost always one: numba matches the types
            try:
                return loop(*self._kernels, *args)
            except TypeError as exc:
                if "No matching definition" not in str(exc):
                    raise
        key = tuple(typeof(a) for a in args)  # about 0.3 ms: only to compile
        with self._lock:
            loop = self._compiled.get(key)
            if loop is None:
                loop = self._compiled[key] = self.compile(*args)
        return loop(*self._kernels, *args)

    def compile(self, *args: Any) -> Any:
        """The compiled dispatcher of ``impl`` for the types of ``args`` (the kernels it
        calls compiled first, for the types they are called with)."""
        function_types = []
        for kernel, argument_types in self._callees:
            sig = tuple(argument_types(*args))
            kernel.compile(sig)
            function_types.append(types.FunctionType(kernel.overloads[sig].signature))
        signature = (*function_types, *(typeof(a) for a in args))
        return njit(signature, **self._options)(self.impl)
