"""Compiling a numba kernel with LLVM's loop vectoriser forced to a width.

LLVM's cost model declines to vectorise some of snowmap's pixel loops that run 3x faster
vectorised (the NRMM passes: 47 against 155 Mpx/s on 2 threads, measured on the figure 1
scene of BENCHMARKS.md). :func:`compile_vectorised` compiles one dispatcher for one
signature with the vector width forced, and drops the harmless "loop not vectorized"
remarks LLVM then prints for loops it still cannot vectorise; :func:`assume` tells LLVM a
condition the caller guarantees, so that a vectorised loop needs no mask for it. Beside
:mod:`snowmap.physics.elementary`, whose exp/sin/cos exist so that these loops vectorise.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile

import llvmlite.binding as llvm
import numba
from llvmlite import ir
from numba import types
from numba.core.compiler_lock import global_compiler_lock
from numba.extending import intrinsic, overload

# Eight float64 lanes: one AVX-512 register, or two AVX2 ones (4 lanes measured 124 Mpx/s
# against 155 on the AVX-512 machine of BENCHMARKS.md; on an AVX2-only CPU 4, 8 and 16
# lanes ran alike). The registers follow numba's target CPU (NUMBA_CPU_NAME and
# NUMBA_CPU_FEATURES, else the host's), which numba's cache key holds: code cached for
# one CPU is not loaded on another (tests/test_isa.py).
VECTOR_WIDTH = 8
# Runtime checks that a loop's arrays do not overlap, at most (LLVM's default, 128, is
# fewer than the ~180 that the NRMM base pass's 5 input and 15 output rows need; they run
# once per row, not per pixel).
MEMORY_CHECKS = 256


def compile_vectorised(dispatcher, args) -> None:
    """Compile ``dispatcher`` for the types of ``args``, or load it from numba's cache,
    with LLVM's loop vector width forced to :data:`VECTOR_WIDTH` (and up to
    :data:`MEMORY_CHECKS` runtime overlap checks allowed).

    The LLVM options are process-wide: they are set and reset under numba's compiler lock,
    which every numba compilation takes, so only this compilation (the kernel and the
    physics it calls, compiled for the first time) sees them.
    """
    if not hasattr(dispatcher, "overloads"):  # NUMBA_DISABLE_JIT: a plain Python function
        return
    signature = tuple(numba.typeof(a) for a in args)
    if signature in dispatcher.overloads:
        return
    with global_compiler_lock, _llvm_remarks_dropped():
        llvm.set_option("snowmap", f"-force-vector-width={VECTOR_WIDTH}")
        llvm.set_option("snowmap", f"-vectorize-memory-check-threshold={MEMORY_CHECKS}")
        try:
            dispatcher.compile(signature)
        finally:
            llvm.set_option("snowmap", "-force-vector-width=0")
            llvm.set_option("snowmap", "-vectorize-memory-check-threshold=128")


def assume(condition) -> None:
    """Tell LLVM that ``condition`` (a bool) holds here (``llvm.assume``): it folds the same
    test further on to true. The caller must guarantee it: where it is false the compiled
    code's behaviour is undefined. Called from Python (``NUMBA_DISABLE_JIT``) it does
    nothing.

    For a branch that guards memory reads in a vectorised loop: LLVM makes such reads masked
    gathers, which its cost model for AVX2 targets splits into a test and a branch per lane
    (the map kernels' deep-snow loop, :func:`snowmap.kernels.nrmm._deep_columns`).
    """


@overload(assume, inline='always')
def _assume_compiled(condition):
    def impl(condition):
        _llvm_assume(condition)
    return impl


@intrinsic
def _llvm_assume(typingctx, condition):
    """:func:`assume` in compiled code: a call of the ``llvm.assume`` intrinsic."""
    def codegen(context, builder, signature, args):
        llvm_assume = builder.module.declare_intrinsic(
            "llvm.assume", fnty=ir.FunctionType(ir.VoidType(), [ir.IntType(1)]))
        builder.call(llvm_assume, [args[0]])
        return context.get_dummy_value()
    return types.none(types.boolean), codegen


@contextlib.contextmanager
def _llvm_remarks_dropped():
    """Drop the lines ``remark: ... loop not vectorized: ...`` that LLVM writes to standard
    error for each loop a forced vector width cannot vectorise (a loop over rows that
    calls a function, the legacy model's pow): they are not errors. Whatever else is
    written to standard error meanwhile is passed on."""
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no standard error to write to
        yield
        return
    with tempfile.TemporaryFile() as captured:
        os.dup2(captured.fileno(), 2)
        try:
            yield
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            captured.seek(0)
            lines = captured.read().decode(errors="replace").splitlines(keepends=True)
            sys.stderr.write("".join(line for line in lines if not line.startswith("remark: ")))
