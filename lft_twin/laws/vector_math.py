"""Four-wide exp, log and expm1 from glibc's vector maths library (libmvec) for the per-node laws.

numba vectorises the node loops of :mod:`lft_twin.laws.fast` but, without a vector maths library
(numba 0.62 dropped Intel SVML; llvmlite's LLVM no longer takes ``-vector-library``), it splits
every vector ``exp``/``log`` back into scalar libm calls, and those calls are most of the friction
law's cost (three per node at 250 Hz). glibc ships AVX2 vector versions (``_ZGVdN4v_exp`` and
friends, glibc >= 2.22; ``expm1`` from 2.35): :func:`vcall4` calls one of them on four consecutive
array elements. Measured on the project machine (Xeon, AVX-512), 256 nodes: Savkoor 22 -> 6 ns per
node, the friction memory 4.6 -> 1.5 ns per node; results within 5e-16 relative of the scalar
libm loops (libmvec's functions are accurate to 4 ulp).

:data:`AVAILABLE` says whether this process can use them (Linux x86-64 with glibc >= 2.35 and a CPU
with AVX2 and FMA); :data:`REASON` says why not. Where they are not available the scalar loops
run: same formulas, same results to the last few ulp.
"""
from __future__ import annotations

import os
import platform

from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

#: Width of the vector calls (AVX2: four doubles).
WIDTH = 4
#: Oldest glibc with all the functions used (``_ZGVdN4v_expm1`` came in 2.35).
MIN_GLIBC = (2, 35)


def _probe() -> tuple[bool, str]:
    if platform.system() != "Linux" or platform.machine() not in ("x86_64", "AMD64"):
        return False, f"not Linux x86-64 ({platform.system()} {platform.machine()})"
    try:
        name, version = os.confstr("CS_GNU_LIBC_VERSION").split()
        glibc = tuple(int(x) for x in version.split(".")[:2])
    except (ValueError, OSError, AttributeError):
        return False, "not glibc"
    if glibc < MIN_GLIBC:
        return False, f"glibc {version} older than {MIN_GLIBC[0]}.{MIN_GLIBC[1]}"
    import llvmlite.binding as ll

    features = ll.get_host_cpu_features()
    if not (features.get("avx2") and features.get("fma")):
        return False, "the CPU lacks AVX2 or FMA"
    try:
        ll.load_library_permanently("libmvec.so.1")
    except RuntimeError as exc:  # pragma: no cover - glibc without libmvec
        return False, f"libmvec not loadable ({exc})"
    return True, ""


#: Whether the vector calls can be used in this process.
AVAILABLE, REASON = _probe()


def _vcall(symbol: str):
    @intrinsic
    def vcall(typingctx, out, x, i):
        """``out[i:i+4] = f(x[i:i+4])`` with the libmvec function ``symbol`` (no bounds check)."""
        sig = types.void(out, x, i)

        def codegen(context, builder, signature, args):
            vty = ir.VectorType(ir.DoubleType(), WIDTH)
            module = builder.module
            try:
                fn = module.get_global(symbol)
            except KeyError:
                fn = ir.Function(module, ir.FunctionType(vty, [vty]), symbol)
            x_arr = context.make_array(signature.args[1])(context, builder, args[1])
            o_arr = context.make_array(signature.args[0])(context, builder, args[0])
            idx = args[2]
            val = builder.load(builder.bitcast(builder.gep(x_arr.data, [idx]), vty.as_pointer()), align=8)
            res = builder.call(fn, [val])
            builder.store(res, builder.bitcast(builder.gep(o_arr.data, [idx]), vty.as_pointer()), align=8)
            return context.get_dummy_value()

        return sig, codegen

    return vcall


vexp4 = _vcall("_ZGVdN4v_exp")
vlog4 = _vcall("_ZGVdN4v_log")
vexpm14 = _vcall("_ZGVdN4v_expm1")
