"""Eight doubles as one value in numba code: explicit SIMD for the lanes of
the sparse ``L D L^T`` (:mod:`pipefsi.solve._kernel_impl`) and of the straight
element's end stiffness (:mod:`pipefsi.elements._straight_kernel`).

numba leaves LLVM's SLP vectoriser off, and its loop vectoriser does not
take the 8-iteration loops over frequency lanes (it cannot prove that the
work arrays do not alias), so each lane was a scalar instruction.  Here a
row of eight doubles of a C-contiguous ``(rows, 8)`` float64 array is loaded
into one LLVM ``<8 x double>`` value, and the arithmetic is done on those
values: LLVM emits one AVX-512 instruction (two AVX2, four SSE2) per
operation.  Measured on a loop of the factor's updates alone (``x -= a t``
over eight complex lanes, split real and imaginary parts): 0.39 ns per
lane and complex multiply-add, against 0.85 ns for the scalar loop.

Complex lanes are kept as two such values, real and imaginary parts
(``(rows, 8)`` arrays each).  Only what the kernels need is defined:

``cload(a, i)``, ``cstore(a, i, re, im)``
    Complex entry ``i`` of an array of interleaved rows: real part in row
    ``2 i``, imaginary part in row ``2 i + 1``.
``vload(a, i)``, ``vstore(a, i, v)``
    Row ``i`` of ``a`` (C-contiguous float64, 2-D; it must have 8 columns,
    which is not checked: the callers allocate ``(rows, 8)`` arrays).
``vsplat(x)``, ``vzero()``
    Every lane ``x`` (or 0).
``v + w``, ``v - w``, ``v * w``, ``v / w``, ``-v``, and a float on either side
    Lane by lane; contraction into FMA allowed, no reassociation, NaN and
    inf propagate.
``vmax(v, w)``, ``vabs(v)``, ``vsqrt(v)``, ``vlane(v, l)``
    Lane-wise maximum (``maxnum``), modulus, square root, and lane ``l``
    as a float.
``vsum(v)``, ``vhmax(v)``
    Sum and maximum of the eight lanes.
``vprefetch(a, i)``
    A hint to bring row ``i`` of ``a`` into the cache (no effect on values).
``xadd``, ``xsub``, ``xmul``, ``xdiv``, ``xneg``
    The same operations with no fast-math flag: IEEE rounding of each, lane
    for lane that of scalar code (the straight element's kernel,
    :mod:`pipefsi.elements._straight_kernel`, repeats numba's scalar
    complex arithmetic with them).
``vset(v, l, x)``
    ``v`` with lane ``l`` replaced by ``x``.
``vsel_lt(a, b, x, y)``, ``vsel_le``, ``vsel_ge``, ``vsel_ne``
    Lane-wise ``x if a < b else y`` (``<=``, ``>=``, ``!=``; a NaN compares
    false, except for ``!=``).
``vrint(v)``, ``vfloor(v)``, ``vcopysign(v, w)``, ``vpow2(n)``
    Nearest integer, floor, ``copysign`` and ``2 ** n`` (integral ``n``
    in ``[-1022, 1023]``), lane-wise and exact: the pieces of the vector
    exponential and sine of the straight kernel.

The lanes are eight, one AVX-512 register of doubles.  :func:`instance`
loads this file a second time as another module with another number of
lanes (16 for the forced response of small models, where the work arrays of
sixteen frequencies still fit in the cache and each index of the pattern is
read once for twice the frequencies); the docstrings say eight for short.
"""

from __future__ import annotations

import operator
import threading

from llvmlite import ir
from numba import types
from numba.core.extending import intrinsic, models, overload, register_model

__all__ = ["WIDTH", "cload", "cstore", "vload", "vstore", "vsplat", "vzero", "vmax", "vabs",
           "vsqrt", "vlane", "vsum", "vhmax", "vprefetch", "xadd", "xsub", "xmul", "xdiv",
           "xneg", "vset", "vsel_lt", "vsel_le", "vsel_ge", "vsel_ne", "vrint", "vfloor",
           "vcopysign", "vpow2"]

#: lanes of one vector value (``_LANES`` is set by :func:`instance` in the
#: namespace of another instance before this code runs)
WIDTH = int(globals().get("_LANES", 8))
_V = ir.VectorType(ir.DoubleType(), WIDTH)
#: LLVM fast-math flags of the arithmetic: contraction into FMA, but not
#: "fast" (it also assumes no NaN and no inf, and let LLVM delete the
#: kernels' finiteness checks) nor reassociation (a fresh compilation and
#: the cached one then summed differently: results differed by 4e-15)
_FAST = ("contract", "nsz", "arcp")


class Vec8Type(types.Type):
    """numba type of eight float64 lanes held as one LLVM vector."""

    def __init__(self):
        super().__init__(name=f"vec{WIDTH}")


vec8 = Vec8Type()


@register_model(Vec8Type)
class _Vec8Model(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, _V)


def _is_rows(a) -> bool:
    return (isinstance(a, types.Array) and a.dtype == types.float64 and a.ndim == 2
            and a.layout == "C")


def _row_pointer(context, builder, aty, arr, i):
    a = context.make_array(aty)(context, builder, arr)
    off = builder.mul(i, ir.Constant(i.type, WIDTH))
    return builder.bitcast(builder.gep(a.data, [off]), _V.as_pointer())


@intrinsic
def vload(typingctx, a, i):
    """Row ``i`` of a C-contiguous ``(rows, 8)`` float64 array."""
    if not (_is_rows(a) and isinstance(i, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        i64 = context.cast(builder, args[1], sig.args[1], types.intp)
        return builder.load(_row_pointer(context, builder, sig.args[0], args[0], i64), align=8)
    return vec8(a, i), codegen


@intrinsic
def vstore(typingctx, a, i, v):
    """Store ``v`` in row ``i`` of a C-contiguous ``(rows, 8)`` float64 array."""
    if not (_is_rows(a) and isinstance(i, types.Integer) and v == vec8):
        return None

    def codegen(context, builder, sig, args):
        i64 = context.cast(builder, args[1], sig.args[1], types.intp)
        builder.store(args[2], _row_pointer(context, builder, sig.args[0], args[0], i64), align=8)
        return context.get_dummy_value()
    return types.void(a, i, v), codegen


@intrinsic
def cload(typingctx, a, i):
    """Complex entry ``i`` of a ``(2 * entries, 8)`` array whose rows ``2 i``
    and ``2 i + 1`` hold the real and imaginary parts: ``(re, im)``."""
    if not (_is_rows(a) and isinstance(i, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        i64 = context.cast(builder, args[1], sig.args[1], types.intp)
        two = builder.mul(i64, ir.Constant(i64.type, 2))
        re = builder.load(_row_pointer(context, builder, sig.args[0], args[0], two), align=8)
        one = builder.add(two, ir.Constant(i64.type, 1))
        im = builder.load(_row_pointer(context, builder, sig.args[0], args[0], one), align=8)
        return context.make_tuple(builder, sig.return_type, (re, im))
    return types.UniTuple(vec8, 2)(a, i), codegen


@intrinsic
def cstore(typingctx, a, i, re, im):
    """Store ``(re, im)`` in complex entry ``i`` (rows ``2 i``, ``2 i + 1``)."""
    if not (_is_rows(a) and isinstance(i, types.Integer) and re == vec8 and im == vec8):
        return None

    def codegen(context, builder, sig, args):
        i64 = context.cast(builder, args[1], sig.args[1], types.intp)
        two = builder.mul(i64, ir.Constant(i64.type, 2))
        builder.store(args[2], _row_pointer(context, builder, sig.args[0], args[0], two), align=8)
        one = builder.add(two, ir.Constant(i64.type, 1))
        builder.store(args[3], _row_pointer(context, builder, sig.args[0], args[0], one), align=8)
        return context.get_dummy_value()
    return types.void(a, i, re, im), codegen


def _splat(builder, x):
    undef = ir.Constant(_V, ir.Undefined)
    one = builder.insert_element(undef, x, ir.Constant(ir.IntType(32), 0))
    return builder.shuffle_vector(one, undef, ir.Constant(ir.VectorType(ir.IntType(32), WIDTH),
                                                           [0] * WIDTH))


@intrinsic
def vsplat(typingctx, x):
    """Every lane ``x``."""
    if not isinstance(x, (types.Float, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        return _splat(builder, context.cast(builder, args[0], sig.args[0], types.float64))
    return vec8(x), codegen


@intrinsic
def vzero(typingctx):
    """Every lane 0."""
    def codegen(context, builder, sig, args):
        return ir.Constant(_V, [0.0] * WIDTH)
    return vec8(), codegen


def _binary(name):
    @intrinsic
    def op(typingctx, v, w):
        if not (v == vec8 and w == vec8):
            return None

        def codegen(context, builder, sig, args):
            return getattr(builder, name)(args[0], args[1], flags=_FAST)
        return vec8(v, w), codegen
    return op


_vadd, _vsub, _vmul, _vdiv = (_binary(n) for n in ("fadd", "fsub", "fmul", "fdiv"))


@intrinsic
def _vneg(typingctx, v):
    if v != vec8:
        return None

    def codegen(context, builder, sig, args):
        return builder.fneg(args[0], flags=_FAST)
    return vec8(v), codegen


def _declare(builder, name, n_args=1, vector=True):
    """The LLVM intrinsic ``name`` on ``<8 x double>`` (or ``double``) arguments."""
    t = _V if vector else ir.DoubleType()
    full = f"{name}.v{WIDTH}f64" if vector else f"{name}.f64"
    fn = builder.module.globals.get(full)
    if fn is None:
        fn = ir.Function(builder.module, ir.FunctionType(t, [t] * n_args), full)
    return fn


def _binary_call(llvm_name):
    @intrinsic
    def op(typingctx, v, w):
        if not (v == vec8 and w == vec8):
            return None

        def codegen(context, builder, sig, args):
            return builder.call(_declare(builder, llvm_name, 2), args)
        return vec8(v, w), codegen
    return op


vmax = _binary_call("llvm.maxnum")
vmax.__doc__ = "Lane-wise maximum (LLVM ``maxnum``: a NaN lane takes the other value)."


def _unary(llvm_name):
    @intrinsic
    def op(typingctx, v):
        if v != vec8:
            return None

        def codegen(context, builder, sig, args):
            return builder.call(_declare(builder, llvm_name), args)
        return vec8(v), codegen
    return op


vabs = _unary("llvm.fabs")
vabs.__doc__ = "Lane-wise modulus."
vsqrt = _unary("llvm.sqrt")
vsqrt.__doc__ = "Lane-wise square root."


@intrinsic
def vprefetch(typingctx, a, i):
    """Prefetch row ``i`` of a C-contiguous ``(rows, 8)`` float64 array into
    the cache (LLVM ``prefetch``, read, high locality); no effect on values."""
    if not (_is_rows(a) and isinstance(i, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        i64 = context.cast(builder, args[1], sig.args[1], types.intp)
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        name = "llvm.prefetch.p0i8"
        fn = builder.module.globals.get(name) or ir.Function(
            builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]), name)
        p = builder.bitcast(_row_pointer(context, builder, sig.args[0], args[0], i64), i8p)
        builder.call(fn, [p, ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()
    return types.void(a, i), codegen


@intrinsic
def vlane(typingctx, v, l):
    """Lane ``l`` of ``v`` as a float."""
    if not (v == vec8 and isinstance(l, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        idx = context.cast(builder, args[1], sig.args[1], types.int32)
        return builder.extract_element(args[0], idx)
    return types.float64(v, l), codegen


def _halves(builder, v, n):
    """The low and high ``n`` lanes of a ``2n``-lane vector."""
    idx = ir.IntType(32)
    lo = builder.shuffle_vector(v, v, ir.Constant(ir.VectorType(idx, n), list(range(n))))
    hi = builder.shuffle_vector(v, v, ir.Constant(ir.VectorType(idx, n), list(range(n, 2 * n))))
    return lo, hi


def _reduce(combine):
    """A horizontal reduction by halving (three vector steps, not seven
    scalar ones)."""
    @intrinsic
    def op(typingctx, v):
        if v != vec8:
            return None

        def codegen(context, builder, sig, args):
            acc, n = args[0], WIDTH
            while n > 1:
                n //= 2
                lo, hi = _halves(builder, acc, n)
                acc = combine(builder, lo, hi, n)
            return builder.extract_element(acc, ir.Constant(ir.IntType(32), 0))
        return types.float64(v), codegen
    return op


def _add_halves(builder, lo, hi, n):
    return builder.fadd(lo, hi, flags=_FAST)


def _max_halves(builder, lo, hi, n):
    t = ir.VectorType(ir.DoubleType(), n)
    name = f"llvm.maxnum.v{n}f64"
    fn = builder.module.globals.get(name) or ir.Function(builder.module,
                                                          ir.FunctionType(t, [t, t]), name)
    return builder.call(fn, [lo, hi])


vsum = _reduce(_add_halves)
vsum.__doc__ = "Sum of the eight lanes (pairwise)."
vhmax = _reduce(_max_halves)
vhmax.__doc__ = "Largest of the eight lanes (NaN lanes ignored)."


def _scalar(t) -> bool:
    return isinstance(t, (types.Float, types.Integer))


def _overload_binary(pyop, vop):
    @overload(pyop)
    def _ov(v, w):
        if v == vec8 and w == vec8:
            return lambda v, w: vop(v, w)
        if v == vec8 and _scalar(w):
            return lambda v, w: vop(v, vsplat(w))
        if _scalar(v) and w == vec8:
            return lambda v, w: vop(vsplat(v), w)
        return None


for _pyop, _vop in ((operator.add, _vadd), (operator.sub, _vsub), (operator.mul, _vmul),
                    (operator.truediv, _vdiv), (operator.iadd, _vadd), (operator.isub, _vsub),
                    (operator.imul, _vmul)):
    _overload_binary(_pyop, _vop)


@overload(operator.neg)
def _ov_neg(v):
    if v == vec8:
        return lambda v: _vneg(v)
    return None



# ------------------------------------------------------------ exact arithmetic
# IEEE operations with no fast-math flag at all (no contraction into FMA, no
# reciprocal for a division, signed zeros kept): lane for lane the same
# rounding as numba's scalar float and complex code
# (:mod:`pipefsi.elements._straight_kernel`).

def _exact_binary(name):
    @intrinsic
    def op(typingctx, v, w):
        if not (v == vec8 and w == vec8):
            return None

        def codegen(context, builder, sig, args):
            return getattr(builder, name)(args[0], args[1])
        return vec8(v, w), codegen
    return op


xadd, xsub, xmul, xdiv = (_exact_binary(n) for n in ("fadd", "fsub", "fmul", "fdiv"))
xadd.__doc__ = "Lane-wise ``v + w``, IEEE exact rounding (no fast-math flag)."
xsub.__doc__ = "Lane-wise ``v - w``, IEEE exact rounding."
xmul.__doc__ = "Lane-wise ``v * w``, IEEE exact rounding (never fused into an FMA)."
xdiv.__doc__ = "Lane-wise ``v / w``, IEEE exact rounding (never a reciprocal)."


@intrinsic
def xneg(typingctx, v):
    """Lane-wise ``-v`` (sign flip, exact)."""
    if v != vec8:
        return None

    def codegen(context, builder, sig, args):
        return builder.fneg(args[0])
    return vec8(v), codegen


@intrinsic
def vset(typingctx, v, l, x):
    """``v`` with lane ``l`` replaced by the float ``x``."""
    if not (v == vec8 and isinstance(l, types.Integer) and isinstance(x, types.Float)):
        return None

    def codegen(context, builder, sig, args):
        idx = context.cast(builder, args[1], sig.args[1], types.int32)
        return builder.insert_element(args[0], args[2], idx)
    return vec8(v, l, x), codegen


def _select(op, ordered):
    @intrinsic
    def sel(typingctx, a, b, x, y):
        if not all(t == vec8 for t in (a, b, x, y)):
            return None

        def codegen(context, builder, sig, args):
            cmp = builder.fcmp_ordered if ordered else builder.fcmp_unordered
            return builder.select(cmp(op, args[0], args[1]), args[2], args[3])
        return vec8(a, b, x, y), codegen
    return sel


vsel_lt = _select("<", True)
vsel_lt.__doc__ = "Lane-wise ``x if a < b else y`` (false where ``a`` or ``b`` is NaN)."
vsel_le = _select("<=", True)
vsel_le.__doc__ = "Lane-wise ``x if a <= b else y`` (false where ``a`` or ``b`` is NaN)."
vsel_ge = _select(">=", True)
vsel_ge.__doc__ = "Lane-wise ``x if a >= b else y`` (false where ``a`` or ``b`` is NaN)."
vsel_ne = _select("!=", False)
vsel_ne.__doc__ = "Lane-wise ``x if a != b else y`` (true where ``a`` or ``b`` is NaN, as ``!=``)."


vrint = _unary("llvm.rint")
vrint.__doc__ = "Lane-wise rounding to the nearest integer (ties to even), exact."
vfloor = _unary("llvm.floor")
vfloor.__doc__ = "Lane-wise floor, exact."


vcopysign = _binary_call("llvm.copysign")
vcopysign.__doc__ = "Lane-wise ``copysign(v, w)``: the modulus of ``v`` with the sign bit of ``w``."


@intrinsic
def vpow2(typingctx, n):
    """Lane-wise ``2 ** n`` for integral ``n`` in ``[-1022, 1023]`` (the
    exponent field set directly: exact; outside that range the bits are
    meaningless, so callers keep ``n`` within it)."""
    if n != vec8:
        return None

    def codegen(context, builder, sig, args):
        i64v = ir.VectorType(ir.IntType(64), WIDTH)
        k = builder.fptosi(args[0], i64v)
        k = builder.add(k, ir.Constant(i64v, [1023] * WIDTH))
        k = builder.shl(k, ir.Constant(i64v, [52] * WIDTH))
        return builder.bitcast(k, _V)
    return vec8(n), codegen


_INSTANCES: dict = {}
_LOCK = threading.Lock()
#: the module that keeps the instances (this one, unless this is an instance)
_CANONICAL = globals().get("_CANONICAL", __name__)


def instance(width: int):
    """This module with ``width`` lanes (``WIDTH``): for 8 the module
    itself, otherwise the same code loaded once more as the module
    ``pipefsi.solve._simd<width>``, with its own vector type and intrinsics."""
    import sys
    width = int(width)
    if width == WIDTH:
        return sys.modules[__name__]
    if _CANONICAL != __name__:                   # asked of an instance: the canonical one keeps them
        return sys.modules[_CANONICAL].instance(width)
    with _LOCK:                                  # one instance per width, whatever the threads
        if width not in _INSTANCES:
            _INSTANCES[width] = _load(width)
        return _INSTANCES[width]


def _load(width: int):
    """This file executed once more as the module of ``width`` lanes."""
    import importlib.util
    import sys
    name = f"{__name__}{width}"
    spec = importlib.util.spec_from_file_location(name, __file__)
    mod = importlib.util.module_from_spec(spec)
    mod._LANES, mod._CANONICAL = width, __name__
    sys.modules[name] = mod              # numba finds the module of its vector type by name
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        del sys.modules[name]
        raise
    return mod
