"""The parameter service (docs/protocol.md §5: PARAM_COUNT … PARAM_DEFAULTS) on the firmware's
table (``firmware.params``): what ``mrs param`` and ``mrs tune`` talk to.

A value set here is in RAM at once and the main loop takes it at its next pass, between
two ticks (a strategy whose gain changed is made again there); ``tick_hz`` and
``watchdog`` are read at boot, so they take effect at the next one. PARAM_SET outside
the row's bounds answers OUT_OF_RANGE and leaves the value as it was; an unknown id
NOT_FOUND. PARAM_SAVE writes both copies of the record (power-fail safe); PARAM_DEFAULTS
puts the defaults in RAM without saving.
"""
from firmware.params import BY_ID, TABLE, OutOfRange
from protocol import commands as C
from protocol.commands import Cmd, Status


class ParamService:
    def __init__(self, params, nvm):
        self.params, self.nvm = params, nvm

    def handlers(self):
        """The PARAM_* handlers for ``Link.serve``."""
        params, nvm = self.params, self.nvm

        def count(payload):
            C.EMPTY.unpack(payload)
            return Status.OK, C.PARAM_COUNT.pack(count=len(TABLE))

        def describe(payload):
            index = C.PARAM_DESC.unpack(payload)["index"]
            if index >= len(TABLE):
                return Status.OUT_OF_RANGE, b""
            p = TABLE[index]
            return Status.OK, C.PARAM_DESCRIBED.pack(
                id=p.id, type=p.type, scale_exp=p.scale_exp, min=p.min, max=p.max, default=p.default,
                unit=p.unit.encode(), name=p.name.encode())

        def get(payload):
            p = BY_ID.get(C.PARAM_ID.unpack(payload)["id"])
            if p is None:
                return Status.NOT_FOUND, b""
            return Status.OK, C.PARAM_VALUE.pack(id=p.id, value=params[p.name])

        def set_(payload):
            req = C.PARAM_VALUE.unpack(payload)
            p = BY_ID.get(req["id"])
            if p is None:
                return Status.NOT_FOUND, b""
            try:
                params.set(p.name, req["value"])
            except OutOfRange:
                return Status.OUT_OF_RANGE, b""
            return Status.OK, C.PARAM_VALUE.pack(id=p.id, value=params[p.name])

        def save(payload):
            C.EMPTY.unpack(payload)
            params.save(nvm)
            return Status.OK, b""

        def defaults(payload):
            C.EMPTY.unpack(payload)
            params.defaults()
            return Status.OK, b""

        return {Cmd.PARAM_COUNT: count, Cmd.PARAM_DESC: describe, Cmd.PARAM_GET: get,
                Cmd.PARAM_SET: set_, Cmd.PARAM_SAVE: save, Cmd.PARAM_DEFAULTS: defaults}
