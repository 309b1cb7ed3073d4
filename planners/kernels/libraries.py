"""numba's code libraries, patched: what a kernel's compile builds, and how a cached kernel
loads (every kernel is a :func:`planners.kernels.compiling.kernel`).

- Only the machine code that runs is built: a library only ever linked into other code (a
  ``kernel(entry=False)`` callee, numba's overloads) is neither optimised on its own nor handed
  to the JIT (:func:`_linked_only_code`).
- A cached kernel loads without numba's registries (:func:`load_without_refresh`), without
  parsing its bitcode until something links against it (:func:`_parse_bitcode_when_linked`),
  without importing numba's implementation modules (:func:`_environments_without_imports`),
  and with Ctrl-C held back for the milliseconds it takes (:func:`_signals_held`).

Each patch checks that what it relies on is there, and leaves numba's own behaviour where it
is not (another release).
"""

from __future__ import annotations

import contextlib
import signal
import struct
import threading
import weakref


def load_without_refresh(cache) -> None:
    """Let ``cache`` (a kernel's ``numba`` disk cache) load a cached kernel without first
    refreshing the target context. numba's own ``load_overload`` refreshes it on every load,
    which on a process's first load imports and installs every typing and lowering registry
    numba has (its random, typed-dict, polynomial, datetime ... implementations): 0.21 of the
    0.33 s a fresh ``armsim run`` spent loading its 12 kernels (cProfile). Only compiling uses
    the registries, and numba's compiler refreshes the context itself before it compiles; the
    cached machine code needs only the runtime (NRT: its allocator's symbols), initialised here.
    Where numba's cache lacks the two methods this relies on (another release), its own
    ``load_overload`` stays."""
    guard = getattr(cache, "_guard_against_spurious_io_errors", None)
    load = getattr(cache, "_load_overload", None)
    try:
        from numba.core.runtime import rtsys
    except ImportError:
        return
    if guard is None or load is None:
        return

    def load_overload(sig, target_context):
        with _signals_held():
            rtsys.initialize(target_context)  # once per process (later calls return at once)
            # None where the guard swallowed an I/O error: numba then compiles, as it would.
            with guard():
                return load(sig, target_context)

    cache.load_overload = load_overload


_HELD = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def _signals_held():
    """SIGINT and SIGTERM held back from the main thread for the few milliseconds a cached
    kernel takes to load, and delivered when it is done. Python runs a signal's handler
    between bytecodes, and a Ctrl-C whose exception lands between llvmlite's call that hands a
    module to the JIT and the line that marks it handed over left a module with two owners:
    "free(): double free detected" as the interrupted process exited (found by signalling
    armsim run 200 times at 0.9-1.25 s; tests/test_kernels.py holds the order). Not around
    compiling, which takes seconds: Ctrl-C must stay prompt there."""
    if not hasattr(signal, "pthread_sigmask") or threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)  # a held signal is delivered now


def _elf_defined_symbols(obj: bytes) -> set[str] | None:
    """The names a 64-bit little-endian ELF object (Linux on x86-64 or AArch64) defines: every
    symbol with a section but the section and file symbols. For a cached kernel these are the
    names numba reads from its bitcode (the defined functions and globals, private constants
    included: tests/test_kernels.py holds the two sets equal). None for another format."""
    if obj[:4] != b"\x7fELF" or obj[4:6] != b"\x02\x01":
        return None
    try:
        return _elf_symbols(obj)
    except (struct.error, ValueError, IndexError):  # not what it says it is: numba reads it
        return None


def _elf_symbols(obj: bytes) -> set[str]:
    """:func:`_elf_defined_symbols` past its header check."""
    (shoff,) = struct.unpack_from("<Q", obj, 0x28)
    entsize, count = struct.unpack_from("<HH", obj, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", obj, shoff + i * entsize) for i in range(count)]
    names: set[str] = set()
    for _, kind, _, _, offset, size, link, _, _, _ in sections:
        if kind != 2:  # SHT_SYMTAB
            continue
        strings = sections[link][4]
        for k in range(size // 24):
            name, info, _, index, _, _ = struct.unpack_from("<IBBHQQ", obj, offset + 24 * k)
            if index == 0 or (info & 0xF) in (3, 4):  # undefined; STT_SECTION, STT_FILE
                continue
            start = strings + name
            names.add(obj[start : obj.index(b"\0", start)].decode())
    return names


def _parse_bitcode_when_linked() -> None:
    """numba loads a cached kernel as its machine code plus the bitcode a later compilation would
    link against, and parses that bitcode at once (6 ms a kernel) only to list the symbols it
    defines. Here a cached library lists them from its machine code (:func:`_elf_defined_symbols`)
    and parses its bitcode only when something links against it (a kernel compiled later that
    calls it): a fresh ``armsim run`` loads 12-13 kernels. Where numba's code library lacks what
    this relies on, or the object is not ELF, numba's own loading stays."""
    try:
        import llvmlite.binding as ll
        from numba.core import codegen
    except ImportError:
        return
    library = getattr(codegen, "CPUCodeLibrary", None)
    original = library.__dict__.get("_unserialize") if library is not None else None
    needed = ("enable_object_caching", "_set_compiled_object", "_finalize_final_module",
              "_get_module_for_linking")  # fmt: skip
    if not isinstance(original, classmethod) or not all(hasattr(library, n) for n in needed):
        return
    if getattr(original.__func__, "_armsim", False):
        return

    def shared(self):
        module = self.__dict__.get("_armsim_shared")
        if module is None and "_armsim_bitcode" in self.__dict__:
            module = ll.parse_bitcode(self.__dict__.pop("_armsim_bitcode"))
            self.__dict__["_armsim_shared"] = module
        return module

    def set_shared(self, module):
        self.__dict__.pop("_armsim_bitcode", None)
        self.__dict__["_armsim_shared"] = module

    def unserialize(cls, codegen_, state):
        name, kind, data = state
        names = _elf_defined_symbols(data[0]) if kind == "object" else None
        defined = getattr(getattr(codegen_, "_engine", None), "_defined_symbols", None)
        if names is None or not isinstance(defined, set):
            return original.__func__(cls, codegen_, state)
        object_code, shared_bitcode = data
        self = codegen_.create_library(name)
        self.enable_object_caching()
        self._set_compiled_object(object_code)
        self.__dict__["_armsim_bitcode"] = shared_bitcode
        self._finalize_final_module()
        defined |= names
        return self

    unserialize._armsim = True
    library._shared_module = property(shared, set_shared)
    library._unserialize = classmethod(unserialize)


_parse_bitcode_when_linked()


def _environments_without_imports() -> None:
    """Let a cached kernel load without importing the numba modules its inlined callees came
    from. Each function compiled into a kernel (numba's own ``np.empty``, ``max``, ... among
    them) has an environment, pickled as its module's name and its constants; numba rebuilds
    it on load by importing that module for its globals. For numba's array implementations
    that import (``numba.np.arrayobj`` with its unicode and char-sequence modules) cost 90 ms
    of a fresh process's first plan, the largest part of what it spends beyond a warm one.
    An environment's globals are read only by object-mode code and its constants by the
    functions that box Python objects; numba's implementations compile in nopython mode, and
    these carry no constants. So an environment of a numba module not imported yet, with no
    constants, is rebuilt with its module's name alone (pickled again as it came); any other
    is numba's own. Where numba lacks what this relies on, its own rebuilding stays."""
    import sys

    from numba.core import environment

    rebuild = getattr(environment, "_rebuild_env", None)
    env_class = getattr(environment, "Environment", None)
    memo = getattr(env_class, "_memo", None)
    if rebuild is None or memo is None or getattr(rebuild, "_armsim", False):
        return

    def _rebuild_env(modname, consts, env_name):
        if (
            isinstance(modname, str)
            and modname.startswith("numba.")
            and modname not in sys.modules
            and len(consts) == 0
            and memo.get(env_name) is None
        ):
            env = env_class({"__name__": modname})
            env.env_name = env_name
            memo[env_name] = env
            return env
        return rebuild(modname, consts, env_name)

    _rebuild_env._armsim = True
    # pickled by reference, as numba's own: numba.core.environment._rebuild_env is this
    _rebuild_env.__module__, _rebuild_env.__qualname__ = rebuild.__module__, rebuild.__qualname__
    environment._rebuild_env = _rebuild_env


_environments_without_imports()

_scope = threading.local()  # .depth: how many kernel compiles this thread is inside


@contextlib.contextmanager
def kernel_compile():
    """The time a kernel compiles (or loads) in this thread: what numba compiles for it then is
    what :func:`_linked_only_code` may leave unbuilt."""
    _scope.depth = getattr(_scope, "depth", 0) + 1
    try:
        yield
    finally:
        _scope.depth -= 1


def _linked_only_code() -> None:
    """Build only the machine code that runs. numba compiles every function it compiles for a
    kernel, callee or its own ``np.empty``, into a library of its own, optimises the library's
    module and hands it to the JIT, which builds its machine code. A caller links in its
    callees' modules, optimises the whole and builds its own machine code from that; a
    callee's own was used only where Python called it, through its Python entry.

    So a library compiled inside a kernel's compile (:func:`kernel_compile`) that defines no
    Python entry (a ``kernel(entry=False)`` callee, numba's overloads) is finalised unoptimised
    (its function passes run) and without going to the JIT, and is cached as its module's
    bitcode instead of machine code. Measured on an empty cache, every group of
    :mod:`planners.warmup` and the renderer's in one process: 164 libraries built to machine
    code, 33 after; 36.1-41.8 CPU-s, 33.3-33.6 after; 29.9-30.4 without the optimisation too,
    the planning as fast (per-family medians within 5 %) and to the same bits.

    Anything that asks such a library for an address (numba's first-class functions, a
    ``cfunc``) gets it optimised and built then, and its environments set, as numba would have
    done at once. A library with recursion's unresolved references goes to the JIT as numba's
    own does. Where numba lacks what this relies on, its own finalising stays."""
    try:
        from numba.core import codegen, cpu
    except ImportError:
        return
    library = getattr(codegen, "JITCodeLibrary", None)
    context = getattr(cpu, "CPUContext", None)
    linker = getattr(getattr(codegen, "RuntimeLinker", None), "PREFIX", None)
    needed = ("_optimize_final_module", "_finalize_final_module", "_finalize_specific",
              "_finalize_dynamic_globals", "_verify_declare_only_symbols",
              "get_pointer_to_function", "serialize_using_object_code")  # fmt: skip
    if None in (library, context, linker) or not hasattr(codegen, "JITCPUCodegen"):
        return
    if not isinstance(codegen.CPUCodeLibrary.__dict__.get("_unserialize"), classmethod):
        return
    if not all(hasattr(library, n) for n in needed) or getattr(library, "_armsim_linked", False):
        return
    get_executable = context.get_executable
    jit_codegen = codegen.JITCPUCodegen
    set_env_now = jit_codegen.set_env
    finalize_module = library._finalize_final_module
    optimize = library._optimize_final_module
    pointer_to = library.get_pointer_to_function
    serialize = library.serialize_using_object_code
    base = codegen.CPUCodeLibrary  # where numba (and _parse_bitcode_when_linked) define it
    unserialize = base.__dict__["_unserialize"].__func__

    def defines(module, name) -> bool:
        try:
            return not module.get_function(name).is_declaration
        except NameError:
            return False

    def linked_only(lib) -> bool:
        return lib.__dict__.get("_armsim_linked_only", False)

    def _get_executable(self, lib, fndesc, env):
        if not linked_only(lib) and getattr(_scope, "depth", 0) and not lib._finalized:
            module = lib._final_module
            lib.__dict__["_armsim_linked_only"] = not (
                defines(module, fndesc.llvm_cpython_wrapper_name)
                or any(g.name.startswith(linker) for g in module.global_variables)
            )
        if not linked_only(lib):
            return get_executable(self, lib, fndesc, env)
        lib._ensure_finalized()
        from numba import _dynfunc

        # as numba's own with no Python entry: a null entry, never called (see _KernelsOnly)
        return _dynfunc.make_function(fndesc.lookup_module(), fndesc.qualname.split(".")[-1],
                                      f"compiled wrapper for {fndesc.qualname!r}", 0, env, (lib,))  # fmt: skip

    def _optimize_final_module(self):
        if not linked_only(self):  # a caller optimises what it links in, with its own code
            optimize(self)

    def _finalize_final_module(self):
        if not linked_only(self):
            return finalize_module(self)
        self._finalize_dynamic_globals()
        self._verify_declare_only_symbols()
        # as numba's own (name-mangled in its class): the object-cache hooks find the library
        self._final_module._CPUCodeLibrary__library = weakref.proxy(self)
        self._finalized = True

    def to_jit(self) -> None:
        """Build the machine code of a library finalised without it."""
        self.__dict__["_armsim_linked_only"] = False
        optimize(self)
        cleanup = self._codegen._add_module(self._final_module)
        if cleanup:
            weakref.finalize(self, cleanup)
        self._finalize_specific()
        from numba.core.environment import lookup_environment

        # every environment its module names, its own and its callees' (as numba's cache does)
        for g in self._final_module.global_variables:
            env = lookup_environment(g.name) if g.name.startswith("_ZN08NumbaEnv") else None
            if env is not None:
                self._codegen.set_env(g.name, env)

    def set_env(self, env_name, env):
        # A library's environment is set where its module is in the JIT: a cached kernel's
        # callees' too (numba's cache sets every environment its module names), and those of a
        # library not there (nowhere to write: numba would write through a null address) are
        # set if it ever goes there (to_jit).
        if self._engine.get_global_value_address(env_name):
            set_env_now(self, env_name, env)

    def get_pointer_to_function(self, name):
        if linked_only(self):
            to_jit(self)
        return pointer_to(self, name)

    def serialize_using_object_code(self):
        if linked_only(self):
            return (self.name, "linked-only", self._final_module.as_bitcode())
        return serialize(self)

    def _unserialize(cls, codegen_, state):
        name, kind, data = state
        if kind != "linked-only":
            return unserialize(cls, codegen_, state)
        import llvmlite.binding as ll

        self = codegen_.create_library(name)
        self.__dict__["_armsim_linked_only"] = True
        self._final_module = ll.parse_bitcode(data)
        self._finalize_final_module()
        return self

    context.get_executable = _get_executable
    jit_codegen.set_env = set_env
    library._optimize_final_module = _optimize_final_module
    library._finalize_final_module = _finalize_final_module
    library.get_pointer_to_function = get_pointer_to_function
    library.serialize_using_object_code = serialize_using_object_code
    base._unserialize = classmethod(_unserialize)
    library._armsim_linked = True


_linked_only_code()
