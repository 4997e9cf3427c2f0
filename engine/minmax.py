"""Largest and smallest of two floats for compiled loops: ``maximum(a, b)`` and ``minimum(a, b)``, and, for
loops whose NaNs are found another way, ``max_of_finite(a, b)`` and ``min_of_finite(a, b)``.

They are LLVM's ``llvm.maximum`` / ``llvm.minimum`` (IEEE 754-2019 maximum and minimum): a NaN in
either argument gives NaN, and −0 < +0. Python's ``max``/``min`` compiled by numba are a compare and
a select instead; in a loop such as ``high[p] = max(high[p], value)`` LLVM turns the select back into
a store made only where the value is larger — a masked store when vectorised, which on AMD's Zen
cores costs several cycles each (measured: the update of two extremes of 104 profiles 3× faster with
these) — and a NaN ``value`` is never stored, so it could hide in an envelope. These always store, and
a NaN propagates into the extremes, where the finite-result checks find it.

Without AVX-512 each is five vector operations (the compare, NaN and signed-zero fix-ups), which made
them a third of the study's envelope pass. ``max_of_finite``/``min_of_finite`` are LLVM's ``maxnum``/
``minnum`` with the flags that say there are no NaNs and the sign of zero does not matter (``nnan nsz``):
one ``vmaxpd``/``vminpd`` (measured: 1.4× on captured calls of the study's envelope pass, 1.14× within
the study's work units; the extremes bit-identical for finite values). Given a NaN they return one of their two arguments, which one is not defined: a loop
may use them only if a NaN that reaches it is also found elsewhere — the envelope checks its last
step's totals, in which a NaN of any earlier step persists (:class:`engine.reducers.MomentEnvelope`).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.extending import intrinsic


def _binary(name: str, flags: tuple[str, ...] = ()):
    @intrinsic
    def call(typingctx, a, b):
        if a != types.float64 or b != types.float64:
            return None
        double = ir.DoubleType()

        def codegen(context, builder, signature, args):
            fn = builder.module.declare_intrinsic(name, (double,), fnty=ir.FunctionType(double, [double, double]))
            return builder.call(fn, args, fastmath=flags)

        return types.float64(types.float64, types.float64), codegen

    return call


maximum = _binary("llvm.maximum")
maximum.__doc__ = "``max(a, b)`` of two float64 (NaN if either is NaN; +0 > −0): for compiled code only."
minimum = _binary("llvm.minimum")
minimum.__doc__ = "``min(a, b)`` of two float64 (NaN if either is NaN; −0 < +0): for compiled code only."
max_of_finite = _binary("llvm.maxnum", ("nnan", "nsz"))
max_of_finite.__doc__ = ("``max(a, b)`` of two finite float64 (a NaN may be dropped; either zero for ±0): for compiled "
                         "code only.")
min_of_finite = _binary("llvm.minnum", ("nnan", "nsz"))
min_of_finite.__doc__ = ("``min(a, b)`` of two finite float64 (a NaN may be dropped; either zero for ±0): for compiled "
                         "code only.")
