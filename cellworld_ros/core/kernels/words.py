"""Eight bytes of the grid as one 64-bit word, at any alignment; a prefetch hint; an atomic count.

numba has no unaligned wide load of its own, and LLVM does not merge eight byte loads into one;
these two intrinsics emit one ``load``/``store`` of an ``i64`` with alignment 1 (x86 is
little-endian: the byte at the lowest address is the word's lowest byte). Nor has it a
prefetch: ``prefetch`` emits ``llvm.prefetch``. Nor atomics: ``fetch_add`` emits an
``atomicrmw add`` (acquire-release: a step's workers take groups with it, and a helper counts
its share ended with it, after its writes), ``load_acquire`` and ``store_release`` an atomic
load and store, for threads that wait for each other by reading a counter."""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.extending import intrinsic


@intrinsic
def load_word(typingctx, array, index):
    """``array[index:index + 8]`` (uint8, contiguous) as one int64."""
    signature = types.int64(array, index)

    def codegen(context, builder, sig, args):
        data = context.make_array(sig.args[0])(context, builder, args[0]).data
        pointer = builder.bitcast(builder.gep(data, [args[1]]), ir.IntType(64).as_pointer())
        return builder.load(pointer, align=1)
    return signature, codegen


@intrinsic
def store_word(typingctx, array, index, word):
    """Write the int64 ``word`` into ``array[index:index + 8]``."""
    signature = types.void(array, index, word)

    def codegen(context, builder, sig, args):
        data = context.make_array(sig.args[0])(context, builder, args[0]).data
        pointer = builder.bitcast(builder.gep(data, [args[1]]), ir.IntType(64).as_pointer())
        value = context.cast(builder, args[2], sig.args[2], types.int64)
        builder.store(value, pointer, align=1)
        return context.get_dummy_value()
    return signature, codegen


@intrinsic
def prefetch(typingctx, array, index):
    """Ask the CPU to bring the cache line of ``array[index]`` (uint8, contiguous) in, to be
    written (``llvm.prefetch``: a hint; it never faults and changes no value). The intrinsic
    is declared by its unsuffixed name, which LLVM maps to the pointer type's overload."""
    signature = types.void(array, index)

    def codegen(context, builder, sig, args):
        data = context.make_array(sig.args[0])(context, builder, args[0]).data
        i32 = ir.IntType(32)
        function = builder.module.declare_intrinsic(
            "llvm.prefetch", fnty=ir.FunctionType(ir.VoidType(), [data.type, i32, i32, i32]))
        write, keep_in_all_levels, data_cache = 1, 3, 1
        builder.call(function, [builder.gep(data, [args[1]]), ir.Constant(i32, write),
                                ir.Constant(i32, keep_in_all_levels), ir.Constant(i32, data_cache)])
        return context.get_dummy_value()
    return signature, codegen


def _int64_at(array, index) -> bool:
    """Whether ``array[index]`` is an int64 element of an array (the atomics' operand)."""
    return (isinstance(array, types.Array) and array.dtype == types.int64
            and isinstance(index, types.Integer))


@intrinsic
def fetch_add(typingctx, array, index):
    """Add 1 to ``array[index]`` (int64, contiguous) atomically; its value before."""
    if not _int64_at(array, index):
        return None  # numba then reports the call as not typed for these arguments
    signature = types.int64(array, index)

    def codegen(context, builder, sig, args):
        data = context.make_array(sig.args[0])(context, builder, args[0]).data
        one = ir.Constant(ir.IntType(64), 1)
        return builder.atomic_rmw("add", builder.gep(data, [args[1]]), one, "acq_rel")
    return signature, codegen


@intrinsic
def load_acquire(typingctx, array, index):
    """``array[index]`` (int64, contiguous) read atomically with acquire order: a loop that
    waits for another thread's store reads memory every time (a plain load may be hoisted out
    of it), and then sees what that thread wrote before its release store."""
    if not _int64_at(array, index):
        return None
    signature = types.int64(array, index)

    def codegen(context, builder, sig, args):
        data = context.make_array(sig.args[0])(context, builder, args[0]).data
        return builder.load_atomic(builder.gep(data, [args[1]]), "acquire", 8)
    return signature, codegen


@intrinsic
def store_release(typingctx, array, index, value):
    """``array[index] = value`` (int64, contiguous) atomically with release order: a thread
    whose acquire load sees it also sees every write made before it."""
    if not (_int64_at(array, index) and isinstance(value, types.Integer)):
        return None
    signature = types.void(array, index, value)

    def codegen(context, builder, sig, args):
        data = context.make_array(sig.args[0])(context, builder, args[0]).data
        word = context.cast(builder, args[2], sig.args[2], types.int64)
        builder.store_atomic(word, builder.gep(data, [args[1]]), "release", 8)
        return context.get_dummy_value()
    return signature, codegen
