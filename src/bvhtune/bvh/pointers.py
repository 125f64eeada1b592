"""numba intrinsics to treat raw addresses as typed pointers and to call a C function pointer.

The build callbacks receive Embree's memory as ``void*``; ``numba.carray`` and pointer
indexing need typed pointers, which numba does not convert to by itself (embree-notes.md).
Calling ``rtcThreadLocalAlloc`` through its address (rather than a ctypes object baked into
the code) keeps the callbacks cacheable with ``cache=True``: the address is read at run time
from the build's user data.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

__all__ = ["as_int32_ptr", "as_int64_ptr", "as_float32_ptr", "as_voidptr", "call_thread_local_alloc",
           "stack_buffer_int32", "stack_buffer_float32", "stack_buffer_float64"]


def _make_cast(target):
    def cast(typingctx, source):
        if not isinstance(source, (types.Integer, types.RawPointer, types.CPointer)):
            return None

        def codegen(context, builder, signature, args):
            llty = context.get_value_type(target)
            if isinstance(source, types.Integer):
                return builder.inttoptr(args[0], llty)
            return builder.bitcast(args[0], llty)

        return target(source), codegen

    return intrinsic(cast)


as_int32_ptr = _make_cast(types.CPointer(types.int32))
as_int64_ptr = _make_cast(types.CPointer(types.int64))
as_float32_ptr = _make_cast(types.CPointer(types.float32))
as_voidptr = _make_cast(types.voidptr)


@intrinsic
def call_thread_local_alloc(typingctx, fn_address, allocator, nbytes, align):
    """Call ``void* rtcThreadLocalAlloc(RTCThreadLocalAllocator, size_t, size_t)`` by address."""
    sig = types.voidptr(types.int64, types.voidptr, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        address, alloc, size, alignment = args
        i8p = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(i8p, [i8p, ir.IntType(64), ir.IntType(64)])
        fn = builder.inttoptr(address, fnty.as_pointer())
        return builder.call(fn, [builder.bitcast(alloc, i8p), size, alignment])

    if not all(isinstance(t, types.Integer) for t in (fn_address, nbytes, align)):
        return None
    return sig, codegen


def _make_stack_buffer(element):
    def stack_buffer(typingctx, count):
        """Pointer to ``count`` elements on the machine stack of the calling function.

        The alloca is placed in the function's entry block, so calling this in a loop does not
        grow the stack; the buffer lives until the function returns.  Used for traversal
        stacks, which would otherwise be a heap allocation per ray.
        """
        if not isinstance(count, types.IntegerLiteral):
            return None
        n = count.literal_value
        target = types.CPointer(element)

        def codegen(context, builder, signature, args):
            llty = context.get_value_type(element)
            from numba.core import cgutils
            return cgutils.alloca_once(builder, llty, size=n)

        return target(count), codegen

    return intrinsic(stack_buffer)


stack_buffer_int32 = _make_stack_buffer(types.int32)
stack_buffer_float32 = _make_stack_buffer(types.float32)
stack_buffer_float64 = _make_stack_buffer(types.float64)
