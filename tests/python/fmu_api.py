"""The FMU's C API through fmpy's low-level FMU2Slave, with status-returning
calls (fmpy raises FMICallException above fmi2Warning and drops the status
of its high-level setters) and a Python logger that records every message."""

import ctypes
from ctypes import byref, c_size_t, create_string_buffer

from fmpy import calloc, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real,
                       fmi2Boolean, fmi2FMUstate, fmi2String, fmi2ValueReference,
                       fmi2Integer, fmi2True)

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
CO_SIMULATION, MODEL_EXCHANGE = 1, 0


class Message:
    def __init__(self, instance, status, category, text):
        self.instance, self.status, self.category, self.text = instance, status, category, text

    @property
    def plain(self):
        """The text as a printf-formatting importer shows it (%% -> %)."""
        return self.text.replace("%%", "%")

    def __repr__(self):
        return f"[{self.status} {self.category}] {self.text}"


def make_callbacks(messages):
    """Callbacks whose logger records (instance, status, category, raw text).
    No printf proxy: the raw text is what the FMU passed."""
    def logger(env, instance, status, category, text):
        messages.append(Message(
            None if instance is None else instance.decode("utf-8", "replace"),
            status,
            None if category is None else category.decode("utf-8", "replace"),
            None if text is None else text.decode("utf-8", "replace")))
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return cb


def status_of(fn, *args):
    """Calls fn and returns its fmi2Status (fmpy raises above Warning)."""
    try:
        r = fn(*args)
    except FMICallException as e:
        return e.status
    return OK if r is None else r


class Slave:
    """One FMU instance. `vr` maps variable names to value references."""

    def __init__(self, model_description, unzipped, name="trms", logging_on=True,
                 guid=None, kind=CO_SIMULATION, instantiate=True):
        self.md = model_description
        self.vr = {v.name: v.valueReference for v in model_description.modelVariables}
        self.messages = []
        self.callbacks = make_callbacks(self.messages)
        self.fmu = FMU2Slave(guid=guid or model_description.guid, unzipDirectory=unzipped,
                             modelIdentifier=model_description.coSimulation.modelIdentifier,
                             instanceName=name)
        self.name = name
        self.time = 0.0
        self.component = None
        if instantiate:
            self.component = self.instantiate(logging_on=logging_on, kind=kind, guid=guid)
            if not self.component:
                raise RuntimeError(f"fmi2Instantiate returned NULL: {self.messages}")

    def instantiate(self, logging_on=True, kind=CO_SIMULATION, guid=None, name=None,
                    resource_location=None):
        """The raw fmi2Instantiate: returns the component (None for NULL)."""
        import pathlib
        loc = resource_location or pathlib.Path(self.fmu.unzipDirectory, "resources").as_uri()
        self.fmu.callbacks = self.callbacks
        c = self.fmu.fmi2Instantiate(
            (self.name if name is None else name).encode(), kind,
            (guid or self.md.guid).encode(), loc.encode(), byref(self.callbacks),
            0, 1 if logging_on else 0)
        self.fmu.component = c
        return c

    # --- life cycle -------------------------------------------------------
    def setup(self, start=0.0, stop=None, tolerance=None):
        self.time = start
        return status_of(self.fmu.setupExperiment, tolerance, start, stop)

    def enter_init(self):
        return status_of(self.fmu.enterInitializationMode)

    def exit_init(self):
        return status_of(self.fmu.exitInitializationMode)

    def initialize(self, start=0.0, stop=None, tolerance=None, reals=None, booleans=None,
                   strings=None):
        """setupExperiment, parameters (instantiated), init mode, exit."""
        assert self.setup(start, stop, tolerance) == OK, self.messages
        if strings:
            assert self.set_string(strings) == OK, self.messages
        if reals:
            assert self.set_real(reals) == OK, self.messages
        if booleans:
            assert self.set_boolean(booleans) == OK, self.messages
        assert self.enter_init() == OK, self.messages
        assert self.exit_init() == OK, self.messages

    def do_step(self, h, t=None):
        tc = self.time if t is None else t
        s = status_of(self.fmu.fmi2DoStep, self.fmu.component, tc, h, fmi2True)
        if s in (OK, WARNING):
            self.time = tc + h
        return s

    def terminate(self):
        return status_of(self.fmu.fmi2Terminate, self.fmu.component)

    def reset(self):
        s = status_of(self.fmu.fmi2Reset, self.fmu.component)
        self.time = 0.0
        return s

    def free(self):
        """fmi2FreeInstance and dlclose, once (a second dlclose would drop
        another holder's reference to the shared library)."""
        if self.fmu is None:
            return
        if self.fmu.component:
            self.fmu.fmi2FreeInstance(self.fmu.component)
            self.fmu.component = None
        self.fmu.freeLibrary()
        self.fmu = None

    # --- values -------------------------------------------------------------
    def _refs(self, names):
        return [self.vr[n] if isinstance(n, str) else n for n in names]

    def set_real(self, values):
        refs = self._refs(values.keys())
        vr = (fmi2ValueReference * len(refs))(*refs)
        val = (fmi2Real * len(refs))(*values.values())
        return status_of(self.fmu.fmi2SetReal, self.fmu.component, vr, len(refs), val)

    def set_boolean(self, values):
        refs = self._refs(values.keys())
        vr = (fmi2ValueReference * len(refs))(*refs)
        val = (fmi2Boolean * len(refs))(*[1 if v else 0 for v in values.values()])
        return status_of(self.fmu.fmi2SetBoolean, self.fmu.component, vr, len(refs), val)

    def set_string(self, values):
        refs = self._refs(values.keys())
        vr = (fmi2ValueReference * len(refs))(*refs)
        val = (fmi2String * len(refs))(*[v.encode() for v in values.values()])
        return status_of(self.fmu.fmi2SetString, self.fmu.component, vr, len(refs), val)

    def get_string(self, names):
        refs = self._refs(names)
        vr = (fmi2ValueReference * len(refs))(*refs)
        val = (fmi2String * len(refs))()
        s = status_of(self.fmu.fmi2GetString, self.fmu.component, vr, len(refs), val)
        assert s == OK, (s, self.messages[-3:])
        return [v.decode() for v in val]

    def get_real_status(self, names):
        refs = self._refs(names)
        vr = (fmi2ValueReference * len(refs))(*refs)
        val = (fmi2Real * len(refs))()
        s = status_of(self.fmu.fmi2GetReal, self.fmu.component, vr, len(refs), val)
        return s, list(val)

    def get_real(self, names):
        s, val = self.get_real_status(names)
        assert s == OK, (s, self.messages[-3:])
        return val

    def get_boolean(self, names):
        refs = self._refs(names)
        vr = (fmi2ValueReference * len(refs))(*refs)
        val = (fmi2Boolean * len(refs))()
        s = status_of(self.fmu.fmi2GetBoolean, self.fmu.component, vr, len(refs), val)
        assert s == OK, (s, self.messages[-3:])
        return [bool(v) for v in val]

    def set_input_derivatives(self, values, order=1):
        refs = self._refs(values.keys())
        vr = (fmi2ValueReference * len(refs))(*refs)
        orders = (fmi2Integer * len(refs))(*[order] * len(refs))
        val = (fmi2Real * len(refs))(*values.values())
        return status_of(self.fmu.fmi2SetRealInputDerivatives, self.fmu.component, vr,
                         len(refs), orders, val)

    def set_debug_logging(self, on, categories):
        cats = (fmi2String * len(categories))(*[c.encode() for c in categories])
        return status_of(self.fmu.fmi2SetDebugLogging, self.fmu.component,
                         1 if on else 0, len(categories), cats)

    # --- FMU state --------------------------------------------------------
    def get_state(self):
        state = fmi2FMUstate()
        s = status_of(self.fmu.fmi2GetFMUstate, self.fmu.component, byref(state))
        assert s == OK, self.messages[-3:]
        return state

    def set_state(self, state):
        return status_of(self.fmu.fmi2SetFMUstate, self.fmu.component, state)

    def free_state(self, state):
        return status_of(self.fmu.fmi2FreeFMUstate, self.fmu.component, byref(state))

    def serialize(self, state):
        size = c_size_t()
        s = status_of(self.fmu.fmi2SerializedFMUstateSize, self.fmu.component, state, byref(size))
        assert s == OK, self.messages[-3:]
        buf = create_string_buffer(size.value)
        s = status_of(self.fmu.fmi2SerializeFMUstate, self.fmu.component, state, buf, size)
        assert s == OK, self.messages[-3:]
        return buf.raw

    def deserialize_status(self, data):
        """(status, state) of fmi2DeSerializeFMUstate on these bytes."""
        state = fmi2FMUstate()
        buf = create_string_buffer(data, size=len(data)) if data else create_string_buffer(1)
        s = status_of(self.fmu.fmi2DeSerializeFMUstate, self.fmu.component, buf,
                      len(data), byref(state))
        return s, state
