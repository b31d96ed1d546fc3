"""The misuse matrix of ``tests/misuse/`` from Python, via ctypes on the packaged .so (issue 4).

The shared library inside the built FMU (``binaries/linux64/GearPair.so``) is loaded with
``ctypes.CDLL``; every one of the 34 FMI 2.0 Co-Simulation functions is declared with argument and
result types exactly as ``fmi2FunctionTypes.h`` says (``fmi2Boolean`` is a C ``int``, counts are
``size_t``, value references ``unsigned int``, enums ``int``, the callbacks are passed by pointer).

Every case of the matrix is one wrong call in a given state. Each must

* return fmi2Error (3),
* log (status fmi2Error) a message that starts with ``"<function>: "`` and names the problem,
* leave every variable's value (and, once stepping, the last successful time) bit for bit as it was,
* leave the instance usable: the next legal call of that state succeeds.

The logger is a real ctypes callback. The FMU calls it C-variadically as
``logger(env, instanceName, status, category, "%s", message)``; like fmpy,
the callback is declared with fixed arguments only, here all six: on x86_64 System V and AArch64
Linux the first six integer/pointer arguments of a variadic call travel exactly as those of a
fixed-argument call. The callback checks that the format is ``"%s"`` and that the component
environment comes back unchanged.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Iterator
from ctypes import (
    CDLL,
    CFUNCTYPE,
    POINTER,
    Structure,
    byref,
    c_char,
    c_char_p,
    c_double,
    c_int,
    c_size_t,
    c_uint,
    c_void_p,
    cast,
    create_string_buffer,
)
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from fmpy.model_description import ModelDescription

# ---- the C types of fmi2TypesPlatform.h / fmi2FunctionTypes.h ---------------------------------

fmi2Component = c_void_p
fmi2ComponentEnvironment = c_void_p
fmi2FMUstate = c_void_p
fmi2ValueReference = c_uint
fmi2Real = c_double
fmi2Integer = c_int
fmi2Boolean = c_int
fmi2Char = c_char
fmi2String = c_char_p
fmi2Byte = c_char
fmi2Status = c_int
fmi2Type = c_int  # enum fmi2Type
fmi2StatusKind = c_int  # enum fmi2StatusKind

fmi2OK, fmi2Error, fmi2Fatal = 0, 3, 4
fmi2ModelExchange, fmi2CoSimulation = 0, 1
fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated = 0, 1, 2, 3

#: the logger with its fixed arguments plus the first variadic one (the message after "%s")
LoggerType = CFUNCTYPE(None, fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                       fmi2String, fmi2String)
AllocateType = CFUNCTYPE(c_void_p, c_size_t, c_size_t)
FreeType = CFUNCTYPE(None, c_void_p)
StepFinishedType = CFUNCTYPE(None, fmi2ComponentEnvironment, fmi2Status)


class fmi2CallbackFunctions(Structure):
    """``fmi2CallbackFunctions`` of fmi2FunctionTypes.h."""

    _fields_ = [
        ("logger", LoggerType),
        ("allocateMemory", AllocateType),
        ("freeMemory", FreeType),
        ("stepFinished", StepFinishedType),
        ("componentEnvironment", fmi2ComponentEnvironment),
    ]


P_VR = POINTER(fmi2ValueReference)
P_REAL = POINTER(fmi2Real)
P_INT = POINTER(fmi2Integer)
P_BOOL = POINTER(fmi2Boolean)
P_STRING = POINTER(fmi2String)
P_STATE = POINTER(fmi2FMUstate)
P_BYTE = POINTER(fmi2Byte)
P_SIZE = POINTER(c_size_t)
P_STATUS = POINTER(fmi2Status)
C = fmi2Component

#: name -> (restype, argtypes), in the order of fmi2FunctionTypes.h
SIGNATURES: dict[str, tuple[Any, list[Any]]] = {
    "fmi2GetTypesPlatform": (c_char_p, []),
    "fmi2GetVersion": (c_char_p, []),
    "fmi2SetDebugLogging": (fmi2Status, [C, fmi2Boolean, c_size_t, P_STRING]),
    "fmi2Instantiate": (fmi2Component, [fmi2String, fmi2Type, fmi2String, fmi2String,
                                        POINTER(fmi2CallbackFunctions), fmi2Boolean,
                                        fmi2Boolean]),
    "fmi2FreeInstance": (None, [C]),
    "fmi2SetupExperiment": (fmi2Status, [C, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                                         fmi2Real]),
    "fmi2EnterInitializationMode": (fmi2Status, [C]),
    "fmi2ExitInitializationMode": (fmi2Status, [C]),
    "fmi2Terminate": (fmi2Status, [C]),
    "fmi2Reset": (fmi2Status, [C]),
    "fmi2GetReal": (fmi2Status, [C, P_VR, c_size_t, P_REAL]),
    "fmi2GetInteger": (fmi2Status, [C, P_VR, c_size_t, P_INT]),
    "fmi2GetBoolean": (fmi2Status, [C, P_VR, c_size_t, P_BOOL]),
    "fmi2GetString": (fmi2Status, [C, P_VR, c_size_t, P_STRING]),
    "fmi2SetReal": (fmi2Status, [C, P_VR, c_size_t, P_REAL]),
    "fmi2SetInteger": (fmi2Status, [C, P_VR, c_size_t, P_INT]),
    "fmi2SetBoolean": (fmi2Status, [C, P_VR, c_size_t, P_BOOL]),
    "fmi2SetString": (fmi2Status, [C, P_VR, c_size_t, P_STRING]),
    "fmi2GetFMUstate": (fmi2Status, [C, P_STATE]),
    "fmi2SetFMUstate": (fmi2Status, [C, fmi2FMUstate]),
    "fmi2FreeFMUstate": (fmi2Status, [C, P_STATE]),
    "fmi2SerializedFMUstateSize": (fmi2Status, [C, fmi2FMUstate, P_SIZE]),
    "fmi2SerializeFMUstate": (fmi2Status, [C, fmi2FMUstate, P_BYTE, c_size_t]),
    "fmi2DeSerializeFMUstate": (fmi2Status, [C, P_BYTE, c_size_t, P_STATE]),
    "fmi2GetDirectionalDerivative": (fmi2Status, [C, P_VR, c_size_t, P_VR, c_size_t, P_REAL,
                                                  P_REAL]),
    "fmi2SetRealInputDerivatives": (fmi2Status, [C, P_VR, c_size_t, P_INT, P_REAL]),
    "fmi2GetRealOutputDerivatives": (fmi2Status, [C, P_VR, c_size_t, P_INT, P_REAL]),
    "fmi2DoStep": (fmi2Status, [C, fmi2Real, fmi2Real, fmi2Boolean]),
    "fmi2CancelStep": (fmi2Status, [C]),
    "fmi2GetStatus": (fmi2Status, [C, fmi2StatusKind, P_STATUS]),
    "fmi2GetRealStatus": (fmi2Status, [C, fmi2StatusKind, P_REAL]),
    "fmi2GetIntegerStatus": (fmi2Status, [C, fmi2StatusKind, P_INT]),
    "fmi2GetBooleanStatus": (fmi2Status, [C, fmi2StatusKind, P_BOOL]),
    "fmi2GetStringStatus": (fmi2Status, [C, fmi2StatusKind, P_STRING]),
}

# value references (src/variables.rs)
XI, EPS, B, FM, FH, OMEGA, PHI, STEPS, LYAP_START, LOCATE, FEXT = 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11
X, V, A, MESH_FORCE, CONTACT, LYAPUNOV = 12, 13, 14, 15, 16, 17
REALS = [XI, EPS, B, FM, FH, OMEGA, PHI, LYAP_START, FEXT, X, V, A, MESH_FORCE, LYAPUNOV]
INTEGERS = [STEPS, CONTACT]
BOOLEANS = [LOCATE]

INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED = (
    "Instantiated", "Initialization", "Stepping", "Terminated")
PHASES = (INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED)
#: the communication point reached by `prepared` in STEPPING / TERMINATED
T_PREPARED = 1.5


def so_path(unzipdir: Path) -> Path:
    """The shared library inside the extracted FMU."""
    path = unzipdir / "binaries" / "linux64" / "GearPair.so"
    if not path.is_file():
        pytest.fail(f"{path} is missing from the FMU; rebuild it with ./scripts/build-fmu",
                    pytrace=False)
    return path


def load_library(path: Path) -> CDLL:
    """Load the FMU's shared library and declare every FMI 2.0 CS function's C signature."""
    lib = CDLL(str(path))
    for name, (restype, argtypes) in SIGNATURES.items():
        function = getattr(lib, name)  # AttributeError = the function is not exported
        function.restype = restype
        function.argtypes = argtypes
    return lib


@pytest.fixture(scope="session")
def lib(unzipdir: Path) -> CDLL:
    """The packaged GearPair.so with all 34 functions declared."""
    return load_library(so_path(unzipdir))


@pytest.fixture(scope="session")
def guid(model_description: ModelDescription) -> bytes:
    """The GUID of the packaged model description."""
    return model_description.guid.encode()


# ---- helpers for C arrays ------------------------------------------------------------------------

def vrs(*refs: int) -> Any:
    """An ``fmi2ValueReference[]``."""
    return (fmi2ValueReference * len(refs))(*refs)


def reals(*values: float) -> Any:
    """An ``fmi2Real[]``."""
    return (fmi2Real * len(values))(*values)


def ints(*values: int) -> Any:
    """An ``fmi2Integer[]`` (also used for fmi2Boolean, which is a C int)."""
    return (c_int * len(values))(*values)


def bits(value: float) -> int:
    """The IEEE-754 bit pattern of a double (so that NaN == NaN and -0.0 != 0.0)."""
    return struct.unpack("<Q", struct.pack("<d", value))[0]


def fnv1a_64(data: bytes) -> int:
    """FNV-1a 64 (src/checksum.rs)."""
    h = 0xCBF29CE484222325
    for byte in data:
        h = ((h ^ byte) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def reseal(blob: bytes | bytearray) -> bytes:
    """Recompute the checksum (last 8 bytes, little-endian) after a deliberate edit."""
    body = bytes(blob[:-8])
    return body + struct.pack("<Q", fnv1a_64(body))


def payload_offset(blob: bytes) -> int:
    """Offset of the payload: magic(8) | version u32 | guid length u32 | guid | payload length
    u32."""
    (guid_length,) = struct.unpack_from("<I", blob, 12)
    return 8 + 4 + 4 + guid_length + 4


# ---- one instance driven through the C ABI -------------------------------------------------------

@dataclass
class Fmu:
    """One GearPair instance created through ``fmi2Instantiate``, with a recording logger."""

    lib: CDLL
    guid: bytes
    name: bytes = b"ctypes instance"
    with_logger: bool = True
    logging_on: bool = False
    log: list[tuple[int, str, str]] = field(default_factory=list)
    protocol_violations: list[str] = field(default_factory=list)
    phase: str = INSTANTIATED
    c: int | None = None

    _serial = [0x5EED0000]

    def __post_init__(self) -> None:
        Fmu._serial[0] += 1
        self.env = Fmu._serial[0]
        self.logger = LoggerType(self._record)
        self.callbacks = fmi2CallbackFunctions()
        if self.with_logger:
            self.callbacks.logger = self.logger
        self.callbacks.componentEnvironment = self.env
        self.c = self.lib.fmi2Instantiate(self.name, fmi2CoSimulation, self.guid,
                                          b"file:///tmp/Gear%20Pair/resources",
                                          byref(self.callbacks), 0, int(self.logging_on))
        assert self.c, f"fmi2Instantiate returned NULL; log: {self.log}"

    def _record(self, env: int | None, name: bytes | None, status: int, category: bytes | None,
                fmt: bytes | None, message: bytes | None) -> None:
        if env != self.env:
            self.protocol_violations.append(f"componentEnvironment {env!r} != {self.env!r}")
        if fmt != b"%s":
            self.protocol_violations.append(f"format {fmt!r} instead of b'%s'")
        if name != self.name:
            self.protocol_violations.append(f"instanceName {name!r} != {self.name!r}")
        self.log.append((status, (category or b"").decode("utf-8", "replace"),
                         (message or b"").decode("utf-8", "replace")))

    # -- checked legal calls
    def ok(self, function: str, *args: Any) -> None:
        """Call a function that must succeed."""
        status = getattr(self.lib, function)(self.c, *args)
        assert status == fmi2OK, f"{function}{args} returned {status}; log: {self.log[-3:]}"

    def set_real(self, vr: int, value: float) -> int:
        """fmi2SetReal of one value; returns the status."""
        return self.lib.fmi2SetReal(self.c, vrs(vr), 1, reals(value))

    def real(self, vr: int) -> float:
        """fmi2GetReal of one value (must succeed)."""
        out = reals(math.nan)
        self.ok("fmi2GetReal", vrs(vr), 1, out)
        return out[0]

    def time(self) -> float:
        """fmi2GetRealStatus(fmi2LastSuccessfulTime)."""
        out = c_double(math.nan)
        self.ok("fmi2GetRealStatus", fmi2LastSuccessfulTime, byref(out))
        return out.value

    def all_values(self) -> tuple[int, ...]:
        """Every variable's value as bits, plus the last successful time once stepping."""
        real_out = reals(*[math.nan] * len(REALS))
        int_out = ints(-7, -7)
        bool_out = ints(-7)
        self.ok("fmi2GetReal", vrs(*REALS), len(REALS), real_out)
        self.ok("fmi2GetInteger", vrs(*INTEGERS), len(INTEGERS), int_out)
        self.ok("fmi2GetBoolean", vrs(*BOOLEANS), len(BOOLEANS), bool_out)
        values = [bits(v) for v in real_out] + list(int_out) + list(bool_out)
        if self.phase in (STEPPING, TERMINATED):
            values.append(bits(self.time()))
        return tuple(values)

    def get_state(self) -> int:
        """A new FMU state handle of this instance."""
        state = fmi2FMUstate()
        self.ok("fmi2GetFMUstate", byref(state))
        assert state.value
        return state.value

    def serialized_state(self) -> bytes:
        """The current state, serialized (the temporary handle is freed again)."""
        state = fmi2FMUstate(self.get_state())
        size = c_size_t(0)
        self.ok("fmi2SerializedFMUstateSize", state, byref(size))
        buffer = create_string_buffer(size.value)
        self.ok("fmi2SerializeFMUstate", state, cast(buffer, P_BYTE), size.value)
        self.ok("fmi2FreeFMUstate", byref(state))
        return buffer.raw

    def deserialize(self, blob: bytes, size: int | None = None) -> int:
        """fmi2DeSerializeFMUstate of ``blob`` (``size`` defaults to its length); the status."""
        buffer = create_string_buffer(blob, max(len(blob), 1))
        state = fmi2FMUstate()
        return self.lib.fmi2DeSerializeFMUstate(self.c, cast(buffer, P_BYTE),
                                                len(blob) if size is None else size, byref(state))

    def free(self) -> None:
        """fmi2FreeInstance (once)."""
        if self.c:
            self.lib.fmi2FreeInstance(self.c)
            self.c = None


def prepared(lib: CDLL, guid: bytes, phase: str, stop_time: float | None = 100.0) -> Fmu:
    """A new instance brought legally into ``phase`` (as tests/common/fmi2.rs `prepared` does)."""
    fmu = Fmu(lib, guid)
    fmu.ok("fmi2SetupExperiment", 0, 0.0, 0.0, int(stop_time is not None), stop_time or 0.0)
    if phase == INSTANTIATED:
        return fmu
    fmu.ok("fmi2EnterInitializationMode")
    fmu.phase = INITIALIZATION
    if phase == INITIALIZATION:
        return fmu
    fmu.ok("fmi2ExitInitializationMode")
    fmu.ok("fmi2DoStep", 0.0, T_PREPARED, 1)
    fmu.phase = STEPPING
    if phase == TERMINATED:
        fmu.ok("fmi2Terminate")
        fmu.phase = TERMINATED
    return fmu


def still_usable(fmu: Fmu) -> None:
    """Legal calls of the instance's phase succeed, up to a step that moves the state."""
    if fmu.phase == TERMINATED:
        fmu.ok("fmi2Reset")
        fmu.phase = INSTANTIATED
    if fmu.phase == INSTANTIATED:
        fmu.ok("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0)
        fmu.ok("fmi2EnterInitializationMode")
        fmu.phase = INITIALIZATION
    if fmu.phase == INITIALIZATION:
        fmu.ok("fmi2ExitInitializationMode")
        fmu.phase = STEPPING
        fmu.ok("fmi2DoStep", 0.0, T_PREPARED, 1)
    t = fmu.time()
    x = fmu.real(X)
    fmu.ok("fmi2DoStep", t, 1.0, 1)
    assert fmu.time() == t + 1.0
    assert fmu.real(X) != x, "a step after the refused call did not move the state"


# ---- the matrix ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    """One wrong call: the function it names, the state it is made in, the call, and the words the
    logged message must contain after ``"<function>: "``."""

    id: str
    function: str
    phase: str
    call: Callable[[Fmu], int]
    message: str
    stop_time: float | None = 100.0


def _other_instance_state(f: Fmu) -> int:
    other = prepared(f.lib, f.guid, STEPPING)
    try:
        handle = other.get_state()
        return f.lib.fmi2SetFMUstate(f.c, handle)
    finally:
        other.free()


def _freed_state(f: Fmu, then: str) -> int:
    state = fmi2FMUstate(f.get_state())
    handle = state.value
    f.ok("fmi2FreeFMUstate", byref(state))
    assert state.value is None, "fmi2FreeFMUstate must set the handle to NULL"
    if then == "set":
        return f.lib.fmi2SetFMUstate(f.c, handle)
    if then == "size":
        return f.lib.fmi2SerializedFMUstateSize(f.c, handle, byref(c_size_t()))
    return f.lib.fmi2FreeFMUstate(f.c, byref(fmi2FMUstate(handle)))


def _serialize_into(f: Fmu, size: int, null_buffer: bool = False) -> int:
    state = fmi2FMUstate(f.get_state())
    buffer = create_string_buffer(max(size, 1))
    return f.lib.fmi2SerializeFMUstate(f.c, state, None if null_buffer else cast(buffer, P_BYTE),
                                       size)


def _edited(f: Fmu, edit: Callable[[bytearray], bytes | bytearray], seal: bool = True) -> int:
    blob = bytearray(f.serialized_state())
    edited = edit(blob)
    return f.deserialize(reseal(edited) if seal else bytes(edited))


def _flip(offset_from: str, delta: int, bit: int = 0) -> Callable[[bytearray], bytearray]:
    def edit(blob: bytearray) -> bytearray:
        base = {"start": 0, "payload": payload_offset(bytes(blob)), "end": len(blob)}[offset_from]
        blob[base + delta] ^= 1 << bit
        return blob
    return edit


def _set_version(version: int) -> Callable[[bytearray], bytearray]:
    def edit(blob: bytearray) -> bytearray:
        struct.pack_into("<I", blob, 8, version)
        return blob
    return edit


def _replace_guid(new_guid: bytes) -> Callable[[bytearray], bytearray]:
    def edit(blob: bytearray) -> bytearray:
        (guid_length,) = struct.unpack_from("<I", blob, 12)
        return (blob[:12] + struct.pack("<I", len(new_guid)) + new_guid
                + blob[16 + guid_length:])
    return edit


def _payload_field(offset: int, fmt: str, value: Any) -> Callable[[bytearray], bytearray]:
    """Overwrite one payload field (offsets per src/state_blob.rs `serialize`)."""
    def edit(blob: bytearray) -> bytearray:
        struct.pack_into(fmt, blob, payload_offset(bytes(blob)) + offset, value)
        return blob
    return edit


def _without_solver(blob: bytearray) -> bytearray:
    """A consistent blob (lengths fixed) whose payload stops before the simulator state, with
    the interface code 0 (none running)."""
    start = payload_offset(bytes(blob))
    payload = bytearray(blob[start:start + P_SOLVER_X])
    payload[P_INTERFACE] = 0
    return (blob[:start - 4] + struct.pack("<I", len(payload)) + payload
            + b"\0" * 8)  # checksum placeholder, resealed by _edited


# payload offsets (src/instance/snapshot.rs): state code u8 | interface u8 (0 none, 1 CS, 2 ME) |
# value count u32 | one f64 per row of the variables table (src/models/gear_pair/table.rs,
# value reference = row + 1; Integers and Booleans as f64, calculated rows 0.0) | startTime f64 |
# hasStop u8 | stop f64 | then (Co-Simulation) the simulator's state (src/numerics/cosim.rs):
# x v tx tv f64 | tangent exponent i64 | lyapunovStarted u8 | lyapunovTime lyapunovLogNorm f64 |
# periods u64 | phase index u32 | offset f64 | mode u8 | then (src/instance/snapshot.rs) the last
# target past that time f64 (format 4)
P_INTERFACE, P_COUNT, P_VALUES = 1, 2, 6


def p_value(vr: int) -> int:
    """Payload offset of the stored value of the variable with value reference ``vr``."""
    return P_VALUES + 8 * (vr - 1)


#: rows of the table: the 30 variables (every importer reads them as scalars)
N_VALUES = 30
P_PHASE, P_XI, P_EPS, P_B, P_OMEGA = 0, p_value(XI), p_value(EPS), p_value(B), p_value(OMEGA)
P_STEPS, P_LOCATE = p_value(STEPS), p_value(LOCATE)
P_START = P_VALUES + 8 * N_VALUES
P_HAS_STOP, P_STOP = P_START + 8, P_START + 9
P_SOLVER_X = P_STOP + 8
P_PHASE_INDEX, P_OFFSET = P_SOLVER_X + 65, P_SOLVER_X + 69


def _null_instance_status(lib: CDLL, function: str) -> int:
    """Call ``function`` with a NULL component and otherwise valid arguments."""
    one_vr, real_out, int_out = vrs(XI), reals(0.0), ints(0)
    string_out = (fmi2String * 1)()
    state = fmi2FMUstate()
    buffer = create_string_buffer(64)
    args: dict[str, tuple[Any, ...]] = {
        "fmi2SetDebugLogging": (1, 0, None),
        "fmi2SetupExperiment": (0, 0.0, 0.0, 0, 0.0),
        "fmi2EnterInitializationMode": (),
        "fmi2ExitInitializationMode": (),
        "fmi2Terminate": (),
        "fmi2Reset": (),
        "fmi2GetReal": (one_vr, 1, real_out),
        "fmi2GetInteger": (vrs(STEPS), 1, int_out),
        "fmi2GetBoolean": (vrs(LOCATE), 1, int_out),
        "fmi2GetString": (one_vr, 1, string_out),
        "fmi2SetReal": (one_vr, 1, reals(0.1)),
        "fmi2SetInteger": (vrs(STEPS), 1, ints(100)),
        "fmi2SetBoolean": (vrs(LOCATE), 1, ints(1)),
        "fmi2SetString": (one_vr, 1, (fmi2String * 1)(b"x")),
        "fmi2GetFMUstate": (byref(state),),
        "fmi2SetFMUstate": (0x1000,),
        "fmi2FreeFMUstate": (byref(state),),
        "fmi2SerializedFMUstateSize": (0x1000, byref(c_size_t())),
        "fmi2SerializeFMUstate": (0x1000, cast(buffer, P_BYTE), 64),
        "fmi2DeSerializeFMUstate": (cast(buffer, P_BYTE), 64, byref(state)),
        "fmi2GetDirectionalDerivative": (vrs(X), 1, one_vr, 1, reals(1.0), real_out),
        "fmi2SetRealInputDerivatives": (vrs(FEXT), 1, ints(1), reals(1.0)),
        "fmi2GetRealOutputDerivatives": (vrs(X), 1, ints(1), real_out),
        "fmi2DoStep": (0.0, 1.0, 1),
        "fmi2CancelStep": (),
        "fmi2GetStatus": (fmi2DoStepStatus, byref(c_int())),
        "fmi2GetRealStatus": (fmi2LastSuccessfulTime, real_out),
        "fmi2GetIntegerStatus": (fmi2DoStepStatus, int_out),
        "fmi2GetBooleanStatus": (fmi2Terminated, int_out),
        "fmi2GetStringStatus": (fmi2PendingStatus, string_out),
    }
    return getattr(lib, function)(None, *args[function])


def cases() -> list[Case]:
    """The matrix (mirrors tests/misuse/ and extends it)."""
    nan, inf = math.nan, math.inf
    r = lambda f, name, *a: getattr(f.lib, name)(f.c, *a)  # noqa: E731
    out_r = lambda: reals(0.0)  # noqa: E731
    out_i = lambda: ints(0)  # noqa: E731
    S = STEPPING
    I, N, T = INSTANTIATED, INITIALIZATION, TERMINATED  # noqa: E741
    c = Case
    return [
        # ---- NULL pointers (the instance itself: see test_null_instance_is_refused)
        c("GetReal-vr-NULL", "fmi2GetReal", S, lambda f: r(f, "fmi2GetReal", None, 1, out_r()),
          "vr is NULL"),
        c("GetReal-value-NULL", "fmi2GetReal", S, lambda f: r(f, "fmi2GetReal", vrs(XI), 1, None),
          "value is NULL"),
        c("SetReal-vr-NULL", "fmi2SetReal", S, lambda f: r(f, "fmi2SetReal", None, 1, reals(0.1)),
          "vr is NULL"),
        c("SetReal-value-NULL", "fmi2SetReal", S, lambda f: r(f, "fmi2SetReal", vrs(XI), 1, None),
          "value is NULL"),
        c("GetInteger-vr-NULL", "fmi2GetInteger", S,
          lambda f: r(f, "fmi2GetInteger", None, 1, out_i()), "vr is NULL"),
        c("GetInteger-value-NULL", "fmi2GetInteger", S,
          lambda f: r(f, "fmi2GetInteger", vrs(STEPS), 1, None), "value is NULL"),
        c("SetInteger-vr-NULL", "fmi2SetInteger", N,
          lambda f: r(f, "fmi2SetInteger", None, 1, ints(100)), "vr is NULL"),
        c("SetInteger-value-NULL", "fmi2SetInteger", N,
          lambda f: r(f, "fmi2SetInteger", vrs(STEPS), 1, None), "value is NULL"),
        c("GetBoolean-vr-NULL", "fmi2GetBoolean", S,
          lambda f: r(f, "fmi2GetBoolean", None, 1, out_i()), "vr is NULL"),
        c("GetBoolean-value-NULL", "fmi2GetBoolean", S,
          lambda f: r(f, "fmi2GetBoolean", vrs(LOCATE), 1, None), "value is NULL"),
        c("SetBoolean-vr-NULL", "fmi2SetBoolean", N,
          lambda f: r(f, "fmi2SetBoolean", None, 1, ints(0)), "vr is NULL"),
        c("SetBoolean-value-NULL", "fmi2SetBoolean", N,
          lambda f: r(f, "fmi2SetBoolean", vrs(LOCATE), 1, None), "value is NULL"),
        c("GetString-value-NULL", "fmi2GetString", S,
          lambda f: r(f, "fmi2GetString", vrs(XI), 1, None), "value is NULL"),
        c("SetString-vr-NULL", "fmi2SetString", S,
          lambda f: r(f, "fmi2SetString", None, 1, (fmi2String * 1)(b"x")), "vr is NULL"),
        c("SetString-value-NULL", "fmi2SetString", S,
          lambda f: r(f, "fmi2SetString", vrs(XI), 1, None), "value is NULL"),
        c("SetDebugLogging-categories-NULL", "fmi2SetDebugLogging", S,
          lambda f: r(f, "fmi2SetDebugLogging", 1, 2, None), "categories is NULL"),
        c("SetDebugLogging-category-NULL", "fmi2SetDebugLogging", S,
          lambda f: r(f, "fmi2SetDebugLogging", 1, 1, (fmi2String * 1)(None)),
          "a category is NULL"),
        c("GetFMUstate-NULL", "fmi2GetFMUstate", S, lambda f: r(f, "fmi2GetFMUstate", None),
          "FMUstate is NULL"),
        c("SetFMUstate-NULL", "fmi2SetFMUstate", S, lambda f: r(f, "fmi2SetFMUstate", None),
          "FMUstate is NULL"),
        c("FreeFMUstate-NULL", "fmi2FreeFMUstate", S, lambda f: r(f, "fmi2FreeFMUstate", None),
          "FMUstate is NULL"),
        c("SerializedFMUstateSize-state-NULL", "fmi2SerializedFMUstateSize", S,
          lambda f: r(f, "fmi2SerializedFMUstateSize", None, byref(c_size_t())),
          "FMUstate is NULL"),
        c("SerializedFMUstateSize-size-NULL", "fmi2SerializedFMUstateSize", S,
          lambda f: r(f, "fmi2SerializedFMUstateSize", f.get_state(), None), "size is NULL"),
        c("SerializeFMUstate-state-NULL", "fmi2SerializeFMUstate", S,
          lambda f: r(f, "fmi2SerializeFMUstate", None, cast(create_string_buffer(4096), P_BYTE),
                      4096), "FMUstate is NULL"),
        c("SerializeFMUstate-buffer-NULL", "fmi2SerializeFMUstate", S,
          lambda f: _serialize_into(f, 4096, null_buffer=True), "serializedState is NULL"),
        c("DeSerializeFMUstate-buffer-NULL", "fmi2DeSerializeFMUstate", S,
          lambda f: r(f, "fmi2DeSerializeFMUstate", None, 100, byref(fmi2FMUstate())),
          "serializedState is NULL"),
        c("DeSerializeFMUstate-state-NULL", "fmi2DeSerializeFMUstate", S,
          lambda f: r(f, "fmi2DeSerializeFMUstate",
                      cast(create_string_buffer(f.serialized_state()), P_BYTE),
                      len(f.serialized_state()), None), "FMUstate is NULL"),
        c("GetRealStatus-value-NULL", "fmi2GetRealStatus", S,
          lambda f: r(f, "fmi2GetRealStatus", fmi2LastSuccessfulTime, None), "value is NULL"),
        c("GetBooleanStatus-value-NULL", "fmi2GetBooleanStatus", S,
          lambda f: r(f, "fmi2GetBooleanStatus", fmi2Terminated, None), "value is NULL"),
        # ---- unknown, out-of-range or mistyped value references
        c("GetReal-vr-0", "fmi2GetReal", S, lambda f: r(f, "fmi2GetReal", vrs(0), 1, out_r()),
          "unknown value reference 0"),
        c("GetReal-vr-99", "fmi2GetReal", S, lambda f: r(f, "fmi2GetReal", vrs(99), 1, out_r()),
          "unknown value reference 99"),
        c("GetReal-vr-4e9", "fmi2GetReal", S,
          lambda f: r(f, "fmi2GetReal", vrs(4_000_000_000), 1, out_r()),
          "unknown value reference 4000000000"),
        c("GetReal-vr-uint-max", "fmi2GetReal", S,
          lambda f: r(f, "fmi2GetReal", vrs(0xFFFFFFFF), 1, out_r()),
          "unknown value reference 4294967295"),
        c("GetReal-second-vr-unknown", "fmi2GetReal", S,
          lambda f: r(f, "fmi2GetReal", vrs(XI, 99), 2, reals(0.0, 0.0)),
          "unknown value reference 99"),
        c("SetReal-vr-unknown", "fmi2SetReal", S,
          lambda f: r(f, "fmi2SetReal", vrs(XI, 99), 2, reals(0.2, 0.3)),
          "unknown value reference 99"),
        c("GetInteger-of-Real", "fmi2GetInteger", S,
          lambda f: r(f, "fmi2GetInteger", vrs(XI), 1, out_i()), "is xi (Real), not a Integer"),
        c("GetBoolean-of-Integer", "fmi2GetBoolean", S,
          lambda f: r(f, "fmi2GetBoolean", vrs(STEPS), 1, out_i()),
          "is stepsPerPeriod (Integer), not a Boolean"),
        c("SetBoolean-of-Real", "fmi2SetBoolean", N,
          lambda f: r(f, "fmi2SetBoolean", vrs(XI), 1, ints(1)), "is xi (Real), not a Boolean"),
        c("SetReal-of-Integer", "fmi2SetReal", N,
          lambda f: r(f, "fmi2SetReal", vrs(STEPS), 1, reals(100.0)),
          "is stepsPerPeriod (Integer), not a Real"),
        c("SetInteger-unknown", "fmi2SetInteger", N,
          lambda f: r(f, "fmi2SetInteger", vrs(1000), 1, ints(1)), "unknown value reference 1000"),
        c("GetString-any", "fmi2GetString", S,
          lambda f: r(f, "fmi2GetString", vrs(XI), 1, (fmi2String * 1)()), "no String variables"),
        c("SetString-any", "fmi2SetString", S,
          lambda f: r(f, "fmi2SetString", vrs(XI), 1, (fmi2String * 1)(b"x")),
          "no String variables"),
        # ---- calls in a state where the standard forbids them
        c("DoStep-Instantiated", "fmi2DoStep", I, lambda f: r(f, "fmi2DoStep", 0.0, 1.0, 1),
          "not allowed in state Instantiated"),
        c("DoStep-Initialization", "fmi2DoStep", N, lambda f: r(f, "fmi2DoStep", 0.0, 1.0, 1),
          "not allowed in state InitializationMode"),
        c("DoStep-Terminated", "fmi2DoStep", T,
          lambda f: r(f, "fmi2DoStep", T_PREPARED, 1.0, 1), "not allowed in state Terminated"),
        c("ExitInit-Instantiated", "fmi2ExitInitializationMode", I,
          lambda f: r(f, "fmi2ExitInitializationMode"), "not allowed in state Instantiated"),
        c("ExitInit-Stepping", "fmi2ExitInitializationMode", S,
          lambda f: r(f, "fmi2ExitInitializationMode"), "not allowed in state StepComplete"),
        c("ExitInit-Terminated", "fmi2ExitInitializationMode", T,
          lambda f: r(f, "fmi2ExitInitializationMode"), "not allowed in state Terminated"),
        c("EnterInit-Initialization", "fmi2EnterInitializationMode", N,
          lambda f: r(f, "fmi2EnterInitializationMode"),
          "not allowed in state InitializationMode"),
        c("EnterInit-Stepping", "fmi2EnterInitializationMode", S,
          lambda f: r(f, "fmi2EnterInitializationMode"), "not allowed in state StepComplete"),
        c("EnterInit-Terminated", "fmi2EnterInitializationMode", T,
          lambda f: r(f, "fmi2EnterInitializationMode"), "not allowed in state Terminated"),
        c("SetupExperiment-Initialization", "fmi2SetupExperiment", N,
          lambda f: r(f, "fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0),
          "not allowed in state InitializationMode"),
        c("SetupExperiment-Stepping", "fmi2SetupExperiment", S,
          lambda f: r(f, "fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0),
          "not allowed in state StepComplete"),
        c("SetupExperiment-Terminated", "fmi2SetupExperiment", T,
          lambda f: r(f, "fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0),
          "not allowed in state Terminated"),
        c("Terminate-Instantiated", "fmi2Terminate", I, lambda f: r(f, "fmi2Terminate"),
          "not allowed in state Instantiated"),
        c("Terminate-Initialization", "fmi2Terminate", N, lambda f: r(f, "fmi2Terminate"),
          "not allowed in state InitializationMode"),
        c("Terminate-twice", "fmi2Terminate", T, lambda f: r(f, "fmi2Terminate"),
          "not allowed in state Terminated"),
        c("SetReal-Terminated", "fmi2SetReal", T,
          lambda f: r(f, "fmi2SetReal", vrs(XI), 1, reals(0.1)), "not allowed in state Terminated"),
        c("SetReal-input-Terminated", "fmi2SetReal", T,
          lambda f: r(f, "fmi2SetReal", vrs(FEXT), 1, reals(0.1)),
          "not allowed in state Terminated"),
        # the state table forbids fmi2SetXXX in Terminated, also with an empty list
        c("SetReal-empty-Terminated", "fmi2SetReal", T,
          lambda f: r(f, "fmi2SetReal", vrs(XI), 0, reals(0.1)), "not allowed in state Terminated"),
        c("SetInteger-empty-Terminated", "fmi2SetInteger", T,
          lambda f: r(f, "fmi2SetInteger", vrs(STEPS), 0, ints(100)),
          "not allowed in state Terminated"),
        c("SetBoolean-empty-Terminated", "fmi2SetBoolean", T,
          lambda f: r(f, "fmi2SetBoolean", vrs(LOCATE), 0, ints(1)),
          "not allowed in state Terminated"),
        c("SetString-empty-Terminated", "fmi2SetString", T,
          lambda f: r(f, "fmi2SetString", vrs(XI), 0, (fmi2String * 1)(b"x")),
          "not allowed in state Terminated"),
        c("GetRealStatus-Instantiated", "fmi2GetRealStatus", I,
          lambda f: r(f, "fmi2GetRealStatus", fmi2LastSuccessfulTime, out_r()),
          "not allowed in state Instantiated"),
        c("GetRealStatus-Initialization", "fmi2GetRealStatus", N,
          lambda f: r(f, "fmi2GetRealStatus", fmi2LastSuccessfulTime, out_r()),
          "not allowed in state InitializationMode"),
        c("GetBooleanStatus-Instantiated", "fmi2GetBooleanStatus", I,
          lambda f: r(f, "fmi2GetBooleanStatus", fmi2Terminated, out_i()),
          "not allowed in state Instantiated"),
        c("CancelStep-Instantiated", "fmi2CancelStep", I, lambda f: r(f, "fmi2CancelStep"),
          "no step is in progress"),
        # ---- fixed parameters / calculated outputs / initial conditions after initialization
        c("SetReal-fixed-omega", "fmi2SetReal", S,
          lambda f: r(f, "fmi2SetReal", vrs(OMEGA), 1, reals(2.0)),
          "cannot set omega: it is a Fixed parameter"),
        c("SetReal-fixed-phi", "fmi2SetReal", S,
          lambda f: r(f, "fmi2SetReal", vrs(PHI), 1, reals(0.5)),
          "cannot set phi: it is a Fixed parameter"),
        c("SetInteger-fixed-stepsPerPeriod", "fmi2SetInteger", S,
          lambda f: r(f, "fmi2SetInteger", vrs(STEPS), 1, ints(100)),
          "cannot set stepsPerPeriod: it is a Fixed parameter"),
        c("SetBoolean-fixed-locateContacts", "fmi2SetBoolean", S,
          lambda f: r(f, "fmi2SetBoolean", vrs(LOCATE), 1, ints(0)),
          "cannot set locateContacts: it is a Fixed parameter"),
        c("SetReal-tunable-then-fixed", "fmi2SetReal", S,
          lambda f: r(f, "fmi2SetReal", vrs(XI, OMEGA), 2, reals(0.2, 2.0)),
          "cannot set omega: it is a Fixed parameter"),
        c("SetReal-x-Stepping", "fmi2SetReal", S,
          lambda f: r(f, "fmi2SetReal", vrs(X), 1, reals(0.2)),
          "cannot set x: it is an output whose start value"),
        c("SetReal-calculated-a", "fmi2SetReal", N,
          lambda f: r(f, "fmi2SetReal", vrs(A), 1, reals(0.1)),
          "cannot set a: it is calculated by the model"),
        c("SetReal-calculated-lyapunov", "fmi2SetReal", S,
          lambda f: r(f, "fmi2SetReal", vrs(LYAPUNOV), 1, reals(0.1)),
          "cannot set lyapunov: it is calculated by the model"),
        c("SetInteger-calculated-contact", "fmi2SetInteger", I,
          lambda f: r(f, "fmi2SetInteger", vrs(CONTACT), 1, ints(1)),
          "cannot set contact: it is calculated by the model"),
        # ---- NaN, infinite and out-of-range values
        c("SetReal-xi-NaN", "fmi2SetReal", S, lambda f: r(f, "fmi2SetReal", vrs(XI), 1, reals(nan)),
          "xi must be finite"),
        c("SetReal-xi-inf", "fmi2SetReal", S, lambda f: r(f, "fmi2SetReal", vrs(XI), 1, reals(inf)),
          "xi must be finite"),
        c("SetReal-xi-negative", "fmi2SetReal", S,
          lambda f: r(f, "fmi2SetReal", vrs(XI), 1, reals(-0.1)),
          "xi = -0.1 is below its minimum 0"),
        c("SetReal-b-negative", "fmi2SetReal", S,
          lambda f: r(f, "fmi2SetReal", vrs(B), 1, reals(-1.0)), "b = -1 is below its minimum 0"),
        c("SetReal-eps-1", "fmi2SetReal", S, lambda f: r(f, "fmi2SetReal", vrs(EPS), 1, reals(1.0)),
          "eps = 1 is above its maximum 0.999"),
        c("SetReal-eps-negative", "fmi2SetReal", N,
          lambda f: r(f, "fmi2SetReal", vrs(EPS), 1, reals(-0.5)),
          "eps = -0.5 is below its minimum 0"),
        c("SetReal-Fm-inf", "fmi2SetReal", S, lambda f: r(f, "fmi2SetReal", vrs(FM), 1, reals(inf)),
          "Fm must be finite"),
        c("SetReal-Fh-minus-inf", "fmi2SetReal", S,
          lambda f: r(f, "fmi2SetReal", vrs(FH), 1, reals(-inf)), "Fh must be finite"),
        c("SetReal-Fext-NaN", "fmi2SetReal", S,
          lambda f: r(f, "fmi2SetReal", vrs(FEXT), 1, reals(nan)), "Fext must be finite"),
        c("SetReal-Fext-NaN-Instantiated", "fmi2SetReal", I,
          lambda f: r(f, "fmi2SetReal", vrs(FEXT), 1, reals(nan)), "Fext must be finite"),
        c("SetReal-lyapunovStart-inf", "fmi2SetReal", S,
          lambda f: r(f, "fmi2SetReal", vrs(LYAP_START), 1, reals(inf)),
          "lyapunovStart must be finite"),
        c("SetReal-NaN-first", "fmi2SetReal", S,
          lambda f: r(f, "fmi2SetReal", vrs(XI, EPS), 2, reals(nan, 0.2)), "xi must be finite"),
        c("SetReal-NaN-second", "fmi2SetReal", S,
          lambda f: r(f, "fmi2SetReal", vrs(XI, EPS), 2, reals(0.2, nan)), "eps must be finite"),
        c("SetReal-same-vr-twice", "fmi2SetReal", S,
          lambda f: r(f, "fmi2SetReal", vrs(XI, XI), 2, reals(0.2, -1.0)),
          "xi = -1 is below its minimum 0"),
        c("SetReal-omega-0", "fmi2SetReal", N,
          lambda f: r(f, "fmi2SetReal", vrs(OMEGA), 1, reals(0.0)),
          "omega = 0 is below its minimum"),
        c("SetReal-omega-huge", "fmi2SetReal", I,
          lambda f: r(f, "fmi2SetReal", vrs(OMEGA), 1, reals(1e7)),
          "omega = 10000000 is above its maximum"),
        c("SetReal-phi-NaN", "fmi2SetReal", N,
          lambda f: r(f, "fmi2SetReal", vrs(PHI), 1, reals(nan)), "phi must be finite"),
        c("SetReal-x-minus-inf", "fmi2SetReal", N,
          lambda f: r(f, "fmi2SetReal", vrs(X), 1, reals(-inf)), "x must be finite"),
        c("SetReal-v-NaN", "fmi2SetReal", I, lambda f: r(f, "fmi2SetReal", vrs(V), 1, reals(nan)),
          "v must be finite"),
        c("SetInteger-steps-0", "fmi2SetInteger", N,
          lambda f: r(f, "fmi2SetInteger", vrs(STEPS), 1, ints(0)),
          "stepsPerPeriod = 0 is below its minimum 1"),
        c("SetInteger-steps-negative", "fmi2SetInteger", I,
          lambda f: r(f, "fmi2SetInteger", vrs(STEPS), 1, ints(-5)),
          "stepsPerPeriod = -5 is below its minimum 1"),
        c("SetInteger-steps-huge", "fmi2SetInteger", N,
          lambda f: r(f, "fmi2SetInteger", vrs(STEPS), 1, ints(1_000_000)),
          "stepsPerPeriod = 1000000 is above its maximum"),
        c("SetBoolean-2", "fmi2SetBoolean", N,
          lambda f: r(f, "fmi2SetBoolean", vrs(LOCATE), 1, ints(2)),
          "locateContacts must be fmi2False (0) or fmi2True (1), got 2"),
        c("SetBoolean-minus-1", "fmi2SetBoolean", I,
          lambda f: r(f, "fmi2SetBoolean", vrs(LOCATE), 1, ints(-1)),
          "locateContacts must be fmi2False (0) or fmi2True (1), got -1"),
        c("SetupExperiment-start-NaN", "fmi2SetupExperiment", I,
          lambda f: r(f, "fmi2SetupExperiment", 0, 0.0, nan, 0, 0.0), "startTime must be finite"),
        c("SetupExperiment-start-inf", "fmi2SetupExperiment", I,
          lambda f: r(f, "fmi2SetupExperiment", 0, 0.0, -inf, 0, 0.0), "startTime must be finite"),
        c("SetupExperiment-stop-before-start", "fmi2SetupExperiment", I,
          lambda f: r(f, "fmi2SetupExperiment", 0, 0.0, 5.0, 1, 1.0),
          "must be a number not before startTime"),
        c("SetupExperiment-stop-NaN", "fmi2SetupExperiment", I,
          lambda f: r(f, "fmi2SetupExperiment", 0, 0.0, 0.0, 1, nan),
          "must be a number not before startTime"),
        c("SetupExperiment-tolerance-negative", "fmi2SetupExperiment", I,
          lambda f: r(f, "fmi2SetupExperiment", 1, -1.0, 0.0, 0, 0.0),
          "tolerance must be positive"),
        c("SetupExperiment-tolerance-NaN", "fmi2SetupExperiment", I,
          lambda f: r(f, "fmi2SetupExperiment", 1, nan, 0.0, 0, 0.0), "tolerance must be positive"),
        # ---- communication steps
        c("DoStep-h-negative", "fmi2DoStep", S, lambda f: r(f, "fmi2DoStep", T_PREPARED, -1.0, 1),
          "communicationStepSize must be positive and finite, got -1"),
        c("DoStep-h-0", "fmi2DoStep", S, lambda f: r(f, "fmi2DoStep", T_PREPARED, 0.0, 1),
          "communicationStepSize must be positive and finite, got 0"),
        c("DoStep-h-minus-0", "fmi2DoStep", S, lambda f: r(f, "fmi2DoStep", T_PREPARED, -0.0, 1),
          "communicationStepSize must be positive and finite, got -0"),
        c("DoStep-h-NaN", "fmi2DoStep", S, lambda f: r(f, "fmi2DoStep", T_PREPARED, nan, 1),
          "communicationStepSize must be positive and finite, got NaN"),
        c("DoStep-h-inf", "fmi2DoStep", S, lambda f: r(f, "fmi2DoStep", T_PREPARED, inf, 1),
          "communicationStepSize must be positive and finite, got inf"),
        c("DoStep-h-minus-inf", "fmi2DoStep", S, lambda f: r(f, "fmi2DoStep", T_PREPARED, -inf, 1),
          "communicationStepSize must be positive and finite, got -inf"),
        c("DoStep-h-too-many-sub-steps", "fmi2DoStep", S,
          lambda f: r(f, "fmi2DoStep", T_PREPARED, 2e6, 1), "sub-steps", stop_time=None),
        c("DoStep-past-stopTime", "fmi2DoStep", S,
          lambda f: r(f, "fmi2DoStep", T_PREPARED, 200.0, 1),
          "after stopTime 100"),
        c("DoStep-t-behind", "fmi2DoStep", S, lambda f: r(f, "fmi2DoStep", 1.4, 1.0, 1),
          "currentCommunicationPoint 1.4 does not match the instance time 1.5"),
        c("DoStep-t-ahead", "fmi2DoStep", S, lambda f: r(f, "fmi2DoStep", 2.5, 1.0, 1),
          "currentCommunicationPoint 2.5 does not match the instance time 1.5"),
        c("DoStep-t-start-again", "fmi2DoStep", S, lambda f: r(f, "fmi2DoStep", 0.0, 1.0, 1),
          "currentCommunicationPoint 0 does not match the instance time 1.5"),
        c("DoStep-t-NaN", "fmi2DoStep", S, lambda f: r(f, "fmi2DoStep", nan, 1.0, 1),
          "currentCommunicationPoint NaN does not match"),
        c("DoStep-t-inf", "fmi2DoStep", S, lambda f: r(f, "fmi2DoStep", inf, 1.0, 1),
          "currentCommunicationPoint inf does not match"),
        c("DoStep-t-off-by-1e-6", "fmi2DoStep", S,
          lambda f: r(f, "fmi2DoStep", T_PREPARED * (1 + 1e-6), 1.0, 1),
          "does not match the instance time 1.5"),
        # ---- FMU states: handles
        c("SetFMUstate-foreign-pointer", "fmi2SetFMUstate", S,
          lambda f: r(f, "fmi2SetFMUstate", 0x1000), "was not made by this FMU"),
        c("SetFMUstate-other-instance", "fmi2SetFMUstate", S, _other_instance_state,
          "not created by this instance"),
        c("SetFMUstate-freed", "fmi2SetFMUstate", S, lambda f: _freed_state(f, "set"),
          "already freed"),
        c("SerializedFMUstateSize-freed", "fmi2SerializedFMUstateSize", S,
          lambda f: _freed_state(f, "size"), "already freed"),
        c("FreeFMUstate-twice", "fmi2FreeFMUstate", S, lambda f: _freed_state(f, "free"),
          "already freed"),
        c("SerializeFMUstate-buffer-too-small", "fmi2SerializeFMUstate", S,
          lambda f: _serialize_into(f, 16), "smaller than the serialized state"),
        c("SerializeFMUstate-size-0", "fmi2SerializeFMUstate", S,
          lambda f: _serialize_into(f, 0), "size 0 is smaller than the serialized state"),
        # ---- FMU states: serialized blobs
        c("DeSerialize-empty", "fmi2DeSerializeFMUstate", S, lambda f: f.deserialize(b""),
          "too short"),
        c("DeSerialize-truncated-15", "fmi2DeSerializeFMUstate", S,
          lambda f: f.deserialize(f.serialized_state()[:15]), "too short"),
        c("DeSerialize-truncated-16", "fmi2DeSerializeFMUstate", S,
          lambda f: f.deserialize(f.serialized_state()[:16]), "truncated"),
        c("DeSerialize-truncated-half", "fmi2DeSerializeFMUstate", S,
          lambda f: f.deserialize(f.serialized_state()[:len(f.serialized_state()) // 2]),
          "truncated"),
        c("DeSerialize-truncated-minus-9", "fmi2DeSerializeFMUstate", S,
          lambda f: f.deserialize(f.serialized_state()[:-9]), "truncated"),
        c("DeSerialize-truncated-minus-1", "fmi2DeSerializeFMUstate", S,
          lambda f: f.deserialize(f.serialized_state()[:-1]), "truncated"),
        c("DeSerialize-size-smaller-than-buffer", "fmi2DeSerializeFMUstate", S,
          lambda f: f.deserialize(f.serialized_state(), size=100), "truncated"),
        c("DeSerialize-trailing-byte", "fmi2DeSerializeFMUstate", S,
          lambda f: f.deserialize(f.serialized_state() + b"\0"), "trailing bytes"),
        c("DeSerialize-bad-magic", "fmi2DeSerializeFMUstate", S,
          lambda f: f.deserialize(b"this is not a GearPair state at all"), "bad magic"),
        c("DeSerialize-corrupted-payload", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _flip("payload", P_XI + 3), seal=False), "checksum mismatch"),
        c("DeSerialize-corrupted-solver", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _flip("payload", P_SOLVER_X + 7, 6), seal=False),
          "checksum mismatch"),
        c("DeSerialize-corrupted-version", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _flip("start", 8, 1), seal=False), "checksum mismatch"),
        c("DeSerialize-corrupted-checksum", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _flip("end", -1, 7), seal=False), "checksum mismatch"),
        c("DeSerialize-version-0", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _set_version(0)), "format version 0"),
        c("DeSerialize-version-5", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _set_version(5)), "format version 5"),
        c("DeSerialize-version-max", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _set_version(0xFFFFFFFF)), "format version 4294967295"),
        c("DeSerialize-other-model-guid-char", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _flip("start", 17, 2)), "belongs to another model"),
        c("DeSerialize-other-model-guid", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _replace_guid(b"{00000000-0000-0000-0000-000000000000}")),
          "belongs to another model"),
        c("DeSerialize-other-model-empty-guid", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _replace_guid(b"")), "belongs to another model"),
        c("DeSerialize-sealed-xi-NaN", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _payload_field(P_XI, "<d", math.nan)), "xi must be finite"),
        c("DeSerialize-sealed-b-negative", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _payload_field(P_B, "<d", -0.5)), "b = -0.5 is below its minimum"),
        c("DeSerialize-sealed-omega-0", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _payload_field(P_OMEGA, "<d", 0.0)), "omega = 0 is below"),
        c("DeSerialize-sealed-steps-0", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _payload_field(P_STEPS, "<d", 0.0)), "stepsPerPeriod = 0 is below"),
        c("DeSerialize-sealed-phase-Fatal", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _payload_field(P_PHASE, "<B", 6)), "state code 6"),
        c("DeSerialize-sealed-phase-unknown", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _payload_field(P_PHASE, "<B", 7)), "state code 7"),
        c("DeSerialize-sealed-value-count", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _payload_field(P_COUNT, "<I", N_VALUES + 1)),
          f"has {N_VALUES + 1} values; this model has {N_VALUES}"),
        c("DeSerialize-sealed-calculated-value", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _payload_field(p_value(A), "<d", 1.0)),
          "stores a value for the calculated a"),
        c("DeSerialize-sealed-flag-2", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _payload_field(P_HAS_STOP, "<B", 2)), "flag byte 2"),
        c("DeSerialize-sealed-solver-flag-only", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _payload_field(P_INTERFACE, "<B", 0)),
          "payload is longer than its fields"),
        c("DeSerialize-sealed-no-solver-in-step-mode", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _without_solver), "is in StepComplete but has no interface running"),
        c("DeSerialize-sealed-solver-x-inf", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _payload_field(P_SOLVER_X, "<d", math.inf)),
          "the serialized state's state 0 is inf"),
        c("DeSerialize-sealed-phase-index", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _payload_field(P_PHASE_INDEX, "<I", 200)),
          "sub-step 200 of a cycle of 200"),
        c("DeSerialize-sealed-offset-negative", "fmi2DeSerializeFMUstate", S,
          lambda f: _edited(f, _payload_field(P_OFFSET, "<d", -1e-3)), "outside one sub-step"),
        # ---- unsupported optional functions and status queries
        c("GetDirectionalDerivative", "fmi2GetDirectionalDerivative", S,
          lambda f: r(f, "fmi2GetDirectionalDerivative", vrs(X), 1, vrs(XI), 1, reals(1.0),
                      out_r()), "providesDirectionalDerivative"),
        c("SetRealInputDerivatives", "fmi2SetRealInputDerivatives", S,
          lambda f: r(f, "fmi2SetRealInputDerivatives", vrs(FEXT), 1, ints(1), reals(1.0)),
          "canInterpolateInputs"),
        c("GetRealOutputDerivatives", "fmi2GetRealOutputDerivatives", S,
          lambda f: r(f, "fmi2GetRealOutputDerivatives", vrs(X), 1, ints(1), out_r()),
          "maxOutputDerivativeOrder"),
        c("CancelStep", "fmi2CancelStep", S, lambda f: r(f, "fmi2CancelStep"),
          "no step is in progress"),
        c("GetStatus", "fmi2GetStatus", S,
          lambda f: r(f, "fmi2GetStatus", fmi2DoStepStatus, byref(c_int())),
          "never returns fmi2Pending"),
        c("GetIntegerStatus", "fmi2GetIntegerStatus", S,
          lambda f: r(f, "fmi2GetIntegerStatus", fmi2LastSuccessfulTime, out_i()),
          "only fmi2LastSuccessfulTime (Real) and fmi2Terminated (Boolean)"),
        c("GetStringStatus", "fmi2GetStringStatus", S,
          lambda f: r(f, "fmi2GetStringStatus", fmi2PendingStatus, (fmi2String * 1)()),
          "never returns fmi2Pending"),
        c("GetRealStatus-kind-Terminated", "fmi2GetRealStatus", S,
          lambda f: r(f, "fmi2GetRealStatus", fmi2Terminated, out_r()),
          "only fmi2LastSuccessfulTime (Real)"),
        c("GetRealStatus-kind-unknown", "fmi2GetRealStatus", S,
          lambda f: r(f, "fmi2GetRealStatus", 99, out_r()), "status kind 99"),
        c("GetBooleanStatus-kind-DoStep", "fmi2GetBooleanStatus", S,
          lambda f: r(f, "fmi2GetBooleanStatus", fmi2DoStepStatus, out_i()),
          "only fmi2LastSuccessfulTime (Real) and fmi2Terminated (Boolean)"),
        c("SetDebugLogging-unknown-category", "fmi2SetDebugLogging", S,
          lambda f: r(f, "fmi2SetDebugLogging", 1, 1, (fmi2String * 1)(b"logEverything")),
          "unknown log category \"logEverything\""),
        c("SetDebugLogging-percent-category", "fmi2SetDebugLogging", S,
          lambda f: r(f, "fmi2SetDebugLogging", 1, 1, (fmi2String * 1)(b"%s%n%s%n")),
          "unknown log category \"%s%n%s%n\""),
    ]


CASES = cases()

#: cases that are FMU bugs (strict xfail: a fix makes them fail until the mark is removed).
#: Fixed: fmi2SetString with nvr = 0 in Terminated is now refused like the other setters.
KNOWN_BUGS: dict[str, str] = {}


def _case_params() -> list[Any]:
    return [pytest.param(case, id=case.id,
                         marks=[pytest.mark.xfail(strict=True, reason=KNOWN_BUGS[case.id])]
                         if case.id in KNOWN_BUGS else [])
            for case in CASES]


def test_the_matrix_is_big_enough() -> None:
    """Issue 4 asks for at least 40 cases; ids are unique."""
    assert len(CASES) >= 40, len(CASES)
    assert len({case.id for case in CASES}) == len(CASES)


@pytest.mark.parametrize("case", _case_params())
def test_misuse_is_refused_logged_and_changes_nothing(lib: CDLL, guid: bytes, case: Case) -> None:
    """The call returns fmi2Error, logs "<function>: <problem>", changes no value, and the
    instance goes on working."""
    fmu = prepared(lib, guid, case.phase, stop_time=case.stop_time)
    try:
        before = fmu.all_values()
        logged_before = len(fmu.log)
        status = case.call(fmu)
        new = fmu.log[logged_before:]
        prefix = f"{case.function}: "
        ours = [(s, m) for s, _, m in new if m.startswith(prefix)]
        assert status == fmi2Error, (
            f"{case.function} in {case.phase} returned {status}, expected fmi2Error (3); "
            f"log: {new}")
        assert ours, f"no log message starting with {prefix!r}; log: {new}"
        assert any(s == fmi2Error and case.message in m for s, m in ours), (
            f"expected a fmi2Error message containing {case.message!r}; got {ours}")
        assert all(category == "logStatusError" for s, category, _ in new if s == fmi2Error), new
        after = fmu.all_values()
        assert after == before, "a refused call changed values: " + ", ".join(
            f"#{i}: {b:#x} -> {a:#x}" for i, (b, a) in enumerate(zip(before, after)) if a != b)
        assert not fmu.protocol_violations, fmu.protocol_violations
        still_usable(fmu)
    finally:
        fmu.free()


# ---- the instance itself: NULL, freeing, instantiation -----------------------------------------

INSTANCE_FUNCTIONS = [name for name in SIGNATURES
                      if name not in ("fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2Instantiate",
                                      "fmi2FreeInstance")]


@pytest.mark.parametrize("function", INSTANCE_FUNCTIONS)
def test_null_instance_is_refused(lib: CDLL, guid: bytes, function: str) -> None:
    """Every function given a NULL fmi2Component returns fmi2Error (nothing to log to) and does not
    touch any live instance."""
    witness = prepared(lib, guid, STEPPING)
    try:
        before = witness.all_values()
        assert _null_instance_status(lib, function) == fmi2Error
        assert witness.all_values() == before
        assert witness.log == []
        still_usable(witness)
    finally:
        witness.free()


def test_free_instance_null_is_harmless(lib: CDLL, guid: bytes) -> None:
    """fmi2FreeInstance(NULL) does nothing; a live instance is unaffected."""
    witness = prepared(lib, guid, STEPPING)
    try:
        lib.fmi2FreeInstance(None)
        lib.fmi2FreeInstance(None)
        still_usable(witness)
    finally:
        witness.free()


def test_version_and_platform(lib: CDLL) -> None:
    """The two instance-free functions."""
    assert lib.fmi2GetVersion() == b"2.0"
    assert lib.fmi2GetTypesPlatform() == b"default"


def _instantiate(lib: CDLL, name: bytes | None, fmu_type: int, guid: bytes | None,
                 callbacks: Any) -> int | None:
    return lib.fmi2Instantiate(name, fmu_type, guid, None, callbacks, 0, 0)


def test_instantiate_refuses_bad_arguments(lib: CDLL, guid: bytes) -> None:
    """NULL callbacks, NULL instanceName, NULL GUID, a foreign GUID and an unknown fmuType: NULL
    is returned, and every refusal that has a logger to tell logs "fmi2Instantiate: <problem>".
    Model Exchange (fmuType 0) is served."""
    fmu = Fmu(lib, guid)  # its callbacks (with the recording logger) are reused below
    try:
        callbacks = byref(fmu.callbacks)
        assert _instantiate(lib, b"n", fmi2CoSimulation, guid, None) is None
        refusals = [
            ((None, fmi2CoSimulation, guid), "fmi2Instantiate: instanceName is NULL"),
            ((b"n", fmi2CoSimulation, None), "fmi2Instantiate: fmuGUID is NULL"),
            ((b"n", fmi2CoSimulation, b"{not-this-model}"),
             "fmi2Instantiate: fmuGUID {not-this-model} matches none of this binary's models"),
            ((b"n", fmi2CoSimulation, b""),
             "fmi2Instantiate: fmuGUID  matches none of this binary's models"),
            ((b"n", 2, guid), "fmi2Instantiate: fmuType 2 is neither fmi2ModelExchange"),
            ((b"n", 7, guid), "fmi2Instantiate: fmuType 7 is neither fmi2ModelExchange"),
        ]
        for (name, fmu_type, g), message in refusals:
            fmu.log.clear()
            fmu.protocol_violations.clear()
            assert _instantiate(lib, name, fmu_type, g, callbacks) is None, message
            assert any(s == fmi2Error and m.startswith(message) for s, _, m in fmu.log), (
                message, fmu.log)
        # a NULL resource location is accepted (this FMU has no resources)
        fmu.log.clear()
        accepted = _instantiate(lib, b"no resources", fmi2CoSimulation, guid, callbacks)
        assert accepted, fmu.log
        lib.fmi2FreeInstance(accepted)
        # the instance whose callbacks were borrowed is untouched
        fmu.log.clear()
        fmu.ok("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0)
        fmu.ok("fmi2EnterInitializationMode")
        fmu.phase = INITIALIZATION
        still_usable(fmu)
    finally:
        fmu.free()


def test_null_logger_inside_valid_callbacks_works(lib: CDLL, guid: bytes) -> None:
    """A callbacks struct whose logger is NULL: the FMU instantiates, refuses misuse with
    fmi2Error without calling the NULL logger (no crash), and simulates normally."""
    quiet = Fmu(lib, guid, with_logger=False, logging_on=True)
    loud = prepared(lib, guid, STEPPING, stop_time=None)
    try:
        quiet.ok("fmi2SetDebugLogging", 1, 0, None)  # all categories on: still nothing to call
        quiet.ok("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0)
        quiet.ok("fmi2EnterInitializationMode")
        quiet.ok("fmi2ExitInitializationMode")
        quiet.phase = STEPPING
        quiet.ok("fmi2DoStep", 0.0, T_PREPARED, 1)
        before = quiet.all_values()
        assert lib.fmi2DoStep(quiet.c, 0.0, -1.0, 1) == fmi2Error
        assert lib.fmi2SetReal(quiet.c, vrs(XI), 1, reals(math.nan)) == fmi2Error
        assert lib.fmi2GetReal(quiet.c, None, 1, reals(0.0)) == fmi2Error
        assert quiet.deserialize(b"garbage") == fmi2Error
        assert lib.fmi2Instantiate(b"n", fmi2CoSimulation, b"{wrong}", None,
                                   byref(quiet.callbacks), 0, 1) is None
        assert quiet.all_values() == before
        assert quiet.log == []
        # same trajectory as an instance with a logger
        for fmu in (quiet, loud):
            fmu.ok("fmi2DoStep", T_PREPARED, 10.0, 1)
        assert quiet.all_values() == loud.all_values()
    finally:
        quiet.free()
        loud.free()


def test_percent_in_instance_name_is_not_a_format(lib: CDLL, guid: bytes) -> None:
    """An instance name and a category full of printf conversions reach the logger verbatim, and
    the message is always passed after a "%s" format (checked by the callback)."""
    fmu = Fmu(lib, guid, name=b"%s%n%x%s", logging_on=True)
    try:
        fmu.ok("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0)
        assert lib.fmi2DoStep(fmu.c, 0.0, 1.0, 1) == fmi2Error
        assert any(m.startswith("fmi2DoStep: ") for _, _, m in fmu.log)
        assert any(m == "fmi2DoStep" and cat == "logCalls" for _, cat, m in fmu.log), fmu.log
        assert not fmu.protocol_violations, fmu.protocol_violations
    finally:
        fmu.free()


# ---- reset in every state ------------------------------------------------------------------------

def _fresh_run(lib: CDLL, guid: bytes) -> tuple[tuple[int, ...], tuple[int, ...]]:
    fmu = Fmu(lib, guid)
    try:
        initial = fmu.all_values()
        fmu.ok("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0)
        fmu.ok("fmi2EnterInitializationMode")
        fmu.ok("fmi2ExitInitializationMode")
        fmu.phase = STEPPING
        fmu.ok("fmi2DoStep", 0.0, 20.0, 1)
        return initial, fmu.all_values()
    finally:
        fmu.free()


@pytest.mark.parametrize("phase", PHASES + ("after-refusals", "after-parameter-changes"))
def test_reset_in_every_state(lib: CDLL, guid: bytes, phase: str) -> None:
    """fmi2Reset returns the instance to the just-instantiated state (start values, time) from
    every state; the run after it equals a fresh instance's bit for bit."""
    initial, stepped = _fresh_run(lib, guid)
    fmu = prepared(lib, guid, STEPPING if phase.startswith("after") else phase)
    try:
        if phase == "after-refusals":
            assert lib.fmi2DoStep(fmu.c, 0.0, 1.0, 1) == fmi2Error
            assert lib.fmi2SetReal(fmu.c, vrs(OMEGA), 1, reals(3.0)) == fmi2Error
        if phase == "after-parameter-changes":
            assert fmu.set_real(XI, 0.17) == fmi2OK
            assert fmu.set_real(FEXT, 0.3) == fmi2OK
            fmu.ok("fmi2DoStep", T_PREPARED, 3.0, 1)
        fmu.ok("fmi2Reset")
        fmu.phase = INSTANTIATED
        assert fmu.all_values() == initial
        assert lib.fmi2GetRealStatus(fmu.c, fmi2LastSuccessfulTime, reals(0.0)) == fmi2Error
        fmu.ok("fmi2Reset")  # reset twice in a row is fine too
        fmu.ok("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0)
        fmu.ok("fmi2EnterInitializationMode")
        fmu.ok("fmi2ExitInitializationMode")
        fmu.phase = STEPPING
        fmu.ok("fmi2DoStep", 0.0, 20.0, 1)
        assert fmu.all_values() == stepped
    finally:
        fmu.free()


# ---- FMU states survive misuse ------------------------------------------------------------------

def test_state_round_trip_after_refused_blobs(lib: CDLL, guid: bytes) -> None:
    """After every kind of refused blob, a good blob still restores and continues bit for bit."""
    fmu = prepared(lib, guid, STEPPING, stop_time=None)
    try:
        blob = fmu.serialized_state()
        fmu.ok("fmi2DoStep", T_PREPARED, 7.0, 1)
        expected = fmu.all_values()
        for bad in (b"", blob[:-1], reseal(bytearray(blob[:8]) + struct.pack("<I", 9) + blob[12:]),
                    blob[:40] + bytes([blob[40] ^ 0xFF]) + blob[41:]):
            assert fmu.deserialize(bad) == fmi2Error
        state = fmi2FMUstate()
        buffer = create_string_buffer(blob, len(blob))
        fmu.ok("fmi2DeSerializeFMUstate", cast(buffer, P_BYTE), len(blob), byref(state))
        fmu.ok("fmi2SetFMUstate", state)
        fmu.ok("fmi2DoStep", T_PREPARED, 7.0, 1)
        assert fmu.all_values() == expected
        fmu.ok("fmi2FreeFMUstate", byref(state))
    finally:
        fmu.free()


def _cases_by_function() -> Iterator[str]:
    yield from sorted({case.function for case in CASES})


def test_every_instance_function_is_in_the_matrix() -> None:
    """Each FMI function that takes an instance has at least one misuse case with a logged
    message (besides the NULL-instance check)."""
    covered = set(_cases_by_function())
    missing = [f for f in INSTANCE_FUNCTIONS
               if f not in covered and f not in ("fmi2Reset",)]  # reset has no misuse: any state
    assert not missing, missing


# ---- forged blobs (valid checksum, absurd content) --------------------------------------------

#: solver-state offsets inside the payload (from P_SOLVER_X: x v tangent_x tangent_v f64 |
#: tangent exponent i64 | lyapunovStarted u8 | lyapunovTime lyapunovLogNorm f64 | periods u64 |
#: phase index u32 | offset f64 | mode u8)
P_TANGENT_X, P_TANGENT_V, P_PERIODS = P_SOLVER_X + 16, P_SOLVER_X + 24, P_SOLVER_X + 57

P_LYAPUNOV_STARTED, P_LYAPUNOV_TIME, P_LYAPUNOV_LOG_NORM = (
    P_SOLVER_X + 40, P_SOLVER_X + 41, P_SOLVER_X + 49)

# fixed: a Lyapunov reference after the state's time, or beyond any reachable log-norm, is refused

FORGED: list[Any] = [
    pytest.param([], id="unchanged"),
    pytest.param([(P_TANGENT_X, "<d", 2.0 ** -70), (P_TANGENT_V, "<d", 0.0)], id="tangent-tiny"),
    # fixed: a tangent vector outside the solver's renormalisation range [2^-64, 2^64] is refused
    pytest.param([(P_TANGENT_X, "<d", 1.7e308), (P_TANGENT_V, "<d", 1.7e308)], id="tangent-huge"),
    # fixed: 2^53 sub-steps or more since the start are refused (grid positions stay exact)
    pytest.param([(P_PERIODS, "<Q", 2**64 - 1)], id="periods-u64-max"),
    pytest.param([(P_PERIODS, "<Q", 2**63)], id="periods-2^63"),
    # fixed: a stop time before the start time (or the state's time) is refused
    pytest.param([(P_HAS_STOP, "<B", 1), (P_STOP, "<d", -1.0)], id="stop-before-start"),
    pytest.param([(P_HAS_STOP, "<B", 1), (P_STOP, "<d", 1.0)], id="stop-before-time"),
    # fixed: xi beyond its maximum (1e6, so that 2 xi v cannot overflow) is refused
    pytest.param([(P_XI, "<d", 1e308)], id="xi-huge-output-inf"),
    pytest.param([(P_LYAPUNOV_STARTED, "<B", 1), (P_LYAPUNOV_TIME, "<d", T_PREPARED - 0.01),
                  (P_LYAPUNOV_LOG_NORM, "<d", -1e307)], id="lyapunov-reference-overflows"),
    pytest.param([(P_LYAPUNOV_STARTED, "<B", 1), (P_LYAPUNOV_TIME, "<d", T_PREPARED + 0.5),
                  (P_LYAPUNOV_LOG_NORM, "<d", 1.7e308)], id="lyapunov-reference-in-the-future"),
]


@pytest.mark.parametrize("edits", FORGED)
def test_forged_blob_is_refused_or_usable(lib: CDLL, guid: bytes,
                                          edits: list[tuple[int, str, Any]]) -> None:
    """A re-checksummed blob with absurd content is either refused by fmi2DeSerializeFMUstate
    (fmi2Error, logged) or restores to a state with finite outputs that steps normally (a step
    of 1.0 returns fmi2OK, advances the time by 1.0 and leaves every output finite).

    Cases marked xfail are FMU bugs found by this test (see their reasons); strict, so that a
    fix makes them fail until the mark is removed."""
    fmu = prepared(lib, guid, STEPPING, stop_time=None)
    try:
        blob = bytearray(fmu.serialized_state())
        start = payload_offset(bytes(blob))
        for offset, fmt, value in edits:
            struct.pack_into(fmt, blob, start + offset, value)
        sealed = reseal(blob)
        buffer = create_string_buffer(sealed, len(sealed))
        state = fmi2FMUstate()
        status = lib.fmi2DeSerializeFMUstate(fmu.c, cast(buffer, P_BYTE), len(sealed),
                                             byref(state))
        if status == fmi2Error:
            assert fmu.log and fmu.log[-1][2].startswith("fmi2DeSerializeFMUstate: "), fmu.log
            return
        assert status == fmi2OK
        fmu.ok("fmi2SetFMUstate", state)
        values = reals(*[math.nan] * len(REALS))
        fmu.ok("fmi2GetReal", vrs(*REALS), len(REALS), values)
        assert all(math.isfinite(v) for v in values), dict(zip(REALS, values))
        t = fmu.time()
        status = lib.fmi2DoStep(fmu.c, t, 1.0, 1)
        assert status == fmi2OK, fmu.log[-1:]
        assert fmu.time() > t, f"fmi2DoStep returned fmi2OK but the time stayed at {t}"
        assert abs(fmu.time() - (t + 1.0)) <= 1e-9 * max(1.0, abs(t)), (t, fmu.time())
        fmu.ok("fmi2GetReal", vrs(*REALS), len(REALS), values)
        assert all(math.isfinite(v) for v in values), (
            "after the step", {vr: v for vr, v in zip(REALS, values) if not math.isfinite(v)})
    finally:
        fmu.free()
