"""Compiled functions called from compiled code through their address, not by name.

Numba links the code of every function that compiled code calls by name into the caller and
optimises it there once more, then again in the caller's caller: each level of the transient's
kernels (run -> step -> band kernels) re-optimised everything under it, which made most of a
transient's first-run compilation. A :class:`NativeFunction` is a function compiled (or loaded
from Numba's cache) on its own for one signature; passed to compiled code (as an argument or a
field of a tuple argument) it is its address, typed by that signature, and ``call_native(f, *args)``
calls it: one indirect call in Numba's own calling convention (exceptions propagate), checked
against the signature when the caller is compiled, so a mismatch is a typing error, never a wrong
call. For calls that do much work each (a band solve, a time step), where inlining gains nothing.

Example::

    band = NativeFunction(kernels.band_matvec, (typeof(abt), typeof(x), typeof(y)))

    @njit(cache=True)
    def twice(band, abt, x, y):
        call_native(band, abt, x, y)
        call_native(band, abt, y, x)
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import NativeValue, intrinsic, models, register_model, typeof_impl, unbox


class NativeFunction:
    """A Numba dispatcher ``fn`` compiled for ``argtypes`` (Numba types): ``address`` (int) and
    ``signature`` (its return type as compiled). Keeps the compiled code alive (the dispatcher)."""

    __slots__ = ("fn", "signature", "address")

    def __init__(self, fn, argtypes):
        argtypes = tuple(argtypes)
        # compiled as a call from Python would be (its cache entry is keyed by the argument types)
        fn.compile(argtypes)
        cres = fn.overloads[argtypes]
        self.fn, self.signature = fn, cres.signature
        self.address = cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)

    def __repr__(self) -> str:
        return f"NativeFunction({self.fn.py_func.__name__}, {self.signature})"


class NativeType(types.Type):
    """Numba type of a NativeFunction: its signature; the value is the address."""

    def __init__(self, signature):
        self.signature = signature
        super().__init__(name=f"native{signature}")

    @property
    def key(self):
        return self.signature.return_type, tuple(self.signature.args)


@typeof_impl.register(NativeFunction)
def _typeof_native(val, c):
    return NativeType(val.signature)


@register_model(NativeType)
class _NativeModel(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, ir.IntType(64))


@unbox(NativeType)
def _unbox_native(typ, obj, c):
    address = c.pyapi.object_getattr_string(obj, "address")
    value = c.pyapi.long_as_longlong(address)
    c.pyapi.decref(address)
    return NativeValue(value, is_error=cgutils.is_not_null(c.builder, c.pyapi.err_occurred()))


@intrinsic
def call_native(typingctx, fn, *args):
    """``fn(*args)`` for a NativeFunction ``fn`` (compiled code only); the argument types must be
    exactly those it was compiled for."""
    if not isinstance(fn, NativeType):
        return None
    if tuple(args) != tuple(fn.signature.args):
        raise TypeError(f"call_native: arguments {tuple(args)} do not match {fn}")
    restype = fn.signature.return_type
    sig = restype(fn, types.StarArgTuple.from_types(args))

    def codegen(context, builder, signature, llargs):
        argtys = tuple(signature.args[1])
        fnty = context.call_conv.get_function_type(restype, argtys)
        callee = builder.inttoptr(llargs[0], fnty.as_pointer())
        status, res = context.call_conv.call_function(builder, callee, restype, argtys,
                                                      cgutils.unpack_tuple(builder, llargs[1]))
        with cgutils.if_unlikely(builder, status.is_error):
            context.call_conv.return_status_propagate(builder, status)
        return res

    return sig, codegen
