"""One reference to a model's arrays, for the compiled code: :class:`KernelState`.

The right-hand side reads ~70 arrays (:class:`~kneesim.model.kernel.KernelData` with its
contact outlines, and the per-process :class:`~kneesim.model.kernel.Scratch`). numba passes
a tuple of arrays to a compiled function as all of its arrays' fields, one argument each,
and unboxes each array at every call from Python; every compiled function that takes the
two tuples therefore carries several thousand lines of argument code, compiled again in
each, and every call from Python costs ~20 us of unboxing (docs/speed.md, "One record for
the model").

A :class:`KernelState` holds the two tuples in one reference-counted heap record (a numba
``StructRef``): compiled functions take that one pointer. It is built once per
``(data, scratch)`` pair (:func:`kernel_state`) and read by :func:`borrowed_members`
without reference counting, as the right-hand side, compiled without numba's
reference-counting runtime, needs.
"""

from __future__ import annotations

import threading
from collections import OrderedDict

import numba
from numba.core import cgutils, types
from numba.core.runtime import nrtdynmod
from numba.experimental import structref
from numba.extending import intrinsic, overload

#: Index of the data pointer in numba's ``NRT_MemInfo`` record (refcount, destructor,
#: destructor argument, data, size: ``numba.core.runtime.nrtdynmod``).
_MEMINFO_DATA_FIELD = 3
#: (data, scratch) pairs whose KernelState is kept: a run's few models and scratches.
STATES_KEPT = 16


@structref.register
class KernelStateType(types.StructRef):
    """numba type of :class:`KernelState`: the fields ``data`` and ``scratch``."""

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class KernelState(structref.StructRefProxy):
    """A model's ``data`` and a process's ``scratch`` as one compiled record; ``address``
    is the record's address, which the compiled loops pass to :func:`call_compiled` (they
    need not know the record's type, so one compiled loop serves every model)."""

    address: int
    right_side: object

    def __new__(cls, data, scratch):
        state, address = _new_state(data, scratch)
        state.address = address
        state.right_side = None  # kneesim.model.kernel.right_side
        return state


structref.define_proxy(KernelState, KernelStateType, ["data", "scratch"])


def _make_state(data, scratch):
    """A new record of ``data`` and ``scratch``: in compiled code the overload below, in
    Python the same record through :class:`KernelState`."""
    return KernelState(data, scratch)


@overload(_make_state)
def _make_state_overload(data, scratch):
    state_type = KernelStateType(fields=(("data", data), ("scratch", scratch)))

    def build(data, scratch):
        state = structref.new(state_type)
        state.data = data
        state.scratch = scratch
        return state

    return build


@intrinsic
def _address_of(typingctx, state):
    """The address of ``state``'s record (its meminfo pointer, all a compiled function
    taking a KernelState receives of it), as an integer."""

    def codegen(context, builder, signature, args):
        ref = cgutils.create_struct_proxy(signature.args[0])(context, builder, value=args[0])
        return builder.ptrtoint(ref.meminfo, context.get_value_type(types.intp))

    return types.intp(state), codegen


@numba.njit(cache=True)
def _new_state(data, scratch):
    state = _make_state(data, scratch)
    return state, _address_of(state)


@intrinsic
def borrowed_members(typingctx, state):
    """``(state.data, state.scratch)`` without taking references to their arrays.

    For code compiled with ``_nrt=False`` only (the right-hand side), which never releases
    what it reads: the caller's reference to ``state`` keeps the arrays alive.
    """
    fields = state.field_dict
    members = types.Tuple((fields["data"], fields["scratch"]))

    def codegen(context, builder, signature, args):
        ref = cgutils.create_struct_proxy(signature.args[0])(context, builder, value=args[0])
        meminfo = builder.bitcast(ref.meminfo, nrtdynmod._meminfo_struct_type.as_pointer())
        raw = builder.load(cgutils.gep_inbounds(builder, meminfo, 0, _MEMINFO_DATA_FIELD))
        payload_type = signature.args[0].get_data_type()
        payload_llvm = context.data_model_manager[payload_type].get_value_type()
        payload = cgutils.create_struct_proxy(payload_type)(
            context, builder, ref=builder.bitcast(raw, payload_llvm.as_pointer()))
        return context.make_tuple(builder, members, [payload.data, payload.scratch])

    return members(state), codegen


#: Arguments of the compiled right-hand side after the state: t [s], y, the contact
#: wrench (nb, 3) and whether to compute contact (``kneesim.model.kernel._evaluate``).
EVALUATE_ARGUMENTS = (types.float64, types.Array(types.float64, 1, "C"),
                      types.Array(types.float64, 2, "C"), types.boolean)  # fmt: skip


@intrinsic
def call_compiled(typingctx, function_at, state_at, t, y, contact_wrench, compute_contact):
    """Call the compiled ``_evaluate(state, t, y, contact_wrench, compute_contact)`` whose
    machine code is at ``function_at``, for the state whose record is at ``state_at``
    (:attr:`KernelState.address`).

    One indirect call in numba's own calling convention, with an exception the callee
    raises passed on. The calling loop neither contains the right-hand side's code nor
    has LLVM optimise it again (numba links a called compiled function into the caller's
    module: docs/speed.md, "Start-up"), and it does not depend on the model's types. A
    KernelState is passed as its record's pointer, so the callee is declared with a
    ``voidptr`` in its place (``kneesim.model.kernel.evaluate_address`` checks that both
    declarations are the same machine-level function type).
    """
    callee_args = (types.voidptr,) + EVALUATE_ARGUMENTS
    signature = types.void(types.intp, types.intp, *EVALUATE_ARGUMENTS)

    def codegen(context, builder, signature, args):
        function_type = context.call_conv.get_function_type(types.void, callee_args)
        function = builder.inttoptr(args[0], function_type.as_pointer())
        state = builder.inttoptr(args[1], context.get_value_type(types.voidptr))
        status, _ = context.call_conv.call_function(builder, function, types.void,
                                                    callee_args, [state, *args[2:]])  # fmt: skip
        with cgutils.if_unlikely(builder, status.is_error):
            context.call_conv.return_status_propagate(builder, status)
        return context.get_dummy_value()

    return signature, codegen


_STATES: OrderedDict = OrderedDict()
_STATES_LOCK = threading.Lock()


def kernel_state(data, scratch) -> KernelState:
    """The :class:`KernelState` of ``data`` and ``scratch`` (built at the first call for the
    pair; the last :data:`STATES_KEPT` pairs are kept, holding their tuples alive)."""
    key = (id(data), id(scratch))  # the kept tuples hold these ids while they are kept
    with _STATES_LOCK:
        found = _STATES.get(key)
        if found is not None:
            _STATES.move_to_end(key)
            return found[2]
    state = KernelState(data, scratch)
    with _STATES_LOCK:
        _STATES[key] = (data, scratch, state)
        while len(_STATES) > STATES_KEPT:
            _STATES.popitem(last=False)
    return state
