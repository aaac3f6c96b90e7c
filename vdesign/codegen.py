"""Compile a CasADi function to a shared library once, cache it, load it on later runs.

:func:`compiled` generates C for a CasADi :class:`casadi.Function` (``casadi.CodeGenerator``), builds it with
the system C compiler (``$CC``, else ``cc`` on ``PATH``) and loads it with :func:`casadi.external`. The library
is cached under :func:`cache_dir` by a SHA-256 of the generated source, the compiler (its resolved path, size
and modification time) and the flags, so a function of the same *structure* is compiled once per machine:
numeric values that vary between runs must be inputs of the function, not constants in it.

Builds are safe when several processes compile the same key at once: each compiles to its own temporary
name in the cache folder and renames the result into place (``os.replace`` is atomic on one file system).
Without a compiler, or when a build fails, :func:`compiled` returns ``None`` and warns once per process
(:class:`CompileWarning`, one line); the caller then evaluates the function interpreted.

Flags: ``-O2 -fPIC -shared``. Measured on the 10 s SMC loop (10 000 samples, 2 cores): ``-O1`` 8.8 ms,
``-O2`` 7.7 ms, ``-O3`` 7.4 ms per run, builds 0.15, 0.25 and 0.28 s; no ``-ffast-math`` and no ``-march``
(they reorder or fuse floating-point operations: results would differ from the interpreted path and between
machines).

Examples
--------
>>> key = source_key("int x;", ["cc"])  # SHA-256 of source, compiler identity, flags, CasADi version
>>> len(key), key == source_key("int x;", ["cc"]), key == source_key("int y;", ["cc"])
(64, True, False)
"""

from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path
from typing import Any

from vdesign.errors import VdesignWarning

__all__ = [
    "CompileWarning",
    "cache_dir",
    "compiled",
    "compiler",
    "FLAGS",
    "package_hash",
    "source_key",
    "structure_key",
]

#: Compiler flags (module docstring: measured against -O1 and -O3).
FLAGS = ("-O2", "-fPIC", "-shared")

#: Seconds a build may take before it counts as failed.
BUILD_TIMEOUT = 300.0

_warned = False
_compiler_id: dict[tuple[str, ...], str] = {}
_package_hash: str | None = None


class CompileWarning(VdesignWarning):
    """The compiled path is unavailable: no C compiler, or the build failed (the run continues interpreted)."""


def cache_dir() -> Path:
    """The cache folder: ``$VDESIGN_CACHE``, else ``$XDG_CACHE_HOME/vdesign``, else ``~/.cache/vdesign``."""
    env = os.environ.get("VDESIGN_CACHE")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "vdesign"


def compiler() -> list[str] | None:
    """The C compiler command: ``$CC`` (split like a shell word list), else ``cc`` or ``gcc`` on ``PATH``."""
    env = os.environ.get("CC", "").strip()
    if env:
        return shlex.split(env)
    for name in ("cc", "gcc"):
        path = shutil.which(name)
        if path:
            return [path]
    return None


def _identify(command: list[str]) -> str:
    """The compiler's identity for the cache key: resolved path, size and modification time of the binary."""
    key = tuple(command)
    if key not in _compiler_id:
        exe = shutil.which(command[0]) or command[0]
        try:
            real = os.path.realpath(exe)
            st = os.stat(real)
            ident = f"{real}:{st.st_size}:{st.st_mtime_ns}"
        except OSError:
            ident = exe
        _compiler_id[key] = " ".join([ident, *command[1:]])
    return _compiler_id[key]


def _warn_once(message: str) -> None:
    global _warned
    if not _warned:
        _warned = True
        # warn_explicit with no source line: the warning prints as one line
        warnings.warn_explicit(message, CompileWarning, filename="vdesign", lineno=0)


def source_key(source: str, command: list[str]) -> str:
    """SHA-256 (hex) of the generated source, the compiler's identity and :data:`FLAGS`."""
    import casadi as ca

    digest = hashlib.sha256()
    for part in (source, _identify(command), " ".join(FLAGS), ca.CasadiMeta.version()):
        digest.update(part.encode())
        digest.update(b"\0")
    return digest.hexdigest()


def generate(fun: Any) -> str:
    """C source of ``fun`` and everything it calls (``casadi.CodeGenerator``, no main, no header)."""
    import casadi as ca

    gen = ca.CodeGenerator(f"{fun.name()}.c", {"with_header": False, "verbose": False})
    gen.add(fun)
    return str(gen.dump())


def package_hash() -> str:
    """SHA-256 (hex) of every ``.py`` file of the installed ``vdesign`` package: relative paths and bytes.

    The code that builds a compiled function, in one number: any edit anywhere in the package gives a new
    value (hashing the whole package, ~70 files, takes ~2 ms of CPU, once per process).
    """
    global _package_hash
    if _package_hash is None:
        root = Path(__file__).resolve().parent
        digest = hashlib.sha256()
        for folder, subfolders, files in os.walk(root):
            subfolders.sort()
            for name in sorted(files):
                if name.endswith(".py"):
                    path = Path(folder) / name
                    digest.update(path.relative_to(root).as_posix().encode())
                    digest.update(b"\0")
                    digest.update(path.read_bytes())
                    digest.update(b"\0")
        _package_hash = digest.hexdigest()
    return _package_hash


class NotStable(TypeError):
    """A value has no text that is the same in every process (a closure, a lambda, an unknown object)."""


def _stable(obj: Any, depth: int = 0) -> str:
    """A text of ``obj`` equal in every process exactly when ``obj`` is equal (:func:`structure_key`)."""
    import dataclasses
    import types

    import numpy as np

    if depth > 30:
        raise NotStable("nesting deeper than 30 levels")
    if obj is None or isinstance(obj, (bool, int, str)) and not isinstance(obj, np.generic):
        return f"{type(obj).__name__}:{obj!r}"
    if isinstance(obj, (float, np.floating)):
        return f"float:{float(obj)!r}"
    if isinstance(obj, bytes):
        return f"bytes:{hashlib.sha256(obj).hexdigest()}"
    if isinstance(obj, np.ndarray):
        data = np.ascontiguousarray(obj).tobytes() if obj.dtype != object else None
        if data is None:
            raise NotStable("a numpy array of objects")
        return f"array:{obj.dtype.str}:{obj.shape}:{hashlib.sha256(data).hexdigest()}"
    if isinstance(obj, (type, types.FunctionType, types.BuiltinFunctionType)):
        qualname = getattr(obj, "__qualname__", "")
        module = getattr(obj, "__module__", None)
        # a lambda or a function defined inside another may close over values its name does not show
        if not module or not qualname or "<" in qualname or getattr(obj, "__closure__", None):
            raise NotStable(f"{qualname or obj!r} is not a module-level name")
        return f"{type(obj).__name__}:{module}.{qualname}"
    if isinstance(obj, (tuple, list)):
        inner = ",".join(_stable(v, depth + 1) for v in obj)
        return f"{type(obj).__name__}({inner})"
    if isinstance(obj, dict):
        inner = ",".join(f"{_stable(k, depth + 1)}={_stable(v, depth + 1)}" for k, v in obj.items())
        return f"dict({inner})"
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        fields = ",".join(f"{f.name}={_stable(getattr(obj, f.name), depth + 1)}" for f in dataclasses.fields(obj))
        return f"{_stable(type(obj), depth + 1)}({fields})"
    raise NotStable(f"no stable text for a {type(obj).__name__}")


def structure_key(*parts: Any) -> str | None:
    """SHA-256 (hex) of ``parts`` (as :func:`_stable` text), :func:`package_hash` and numpy's version.

    ``parts`` are the inputs that define a generated function's structure (the recipe's name, the types and
    flags, a signature from :func:`parametrise`); the package hash stands for the code that builds it from
    them. Together they determine the function, so :func:`compiled` can look its library up with this key
    without building the function. ``None`` when a part has no stable text (a closure, a lambda, an object
    of an unknown type): the caller then keys on the generated source.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Flags:
    ...     stops: bool
    >>> import math
    >>> a = structure_key("loop", Flags(True), 4, math.sqrt)
    >>> a == structure_key("loop", Flags(True), 4, math.sqrt), a == structure_key("loop", Flags(False), 4, math.sqrt)
    (True, False)
    >>> structure_key("loop", lambda x: x) is None
    True
    """
    import numpy as np

    try:
        text = "\0".join(_stable(part) for part in parts)
    except NotStable:
        return None
    digest = hashlib.sha256()
    for piece in (text, package_hash(), np.__version__):
        digest.update(piece.encode())
        digest.update(b"\0")
    return digest.hexdigest()


def compiled(
    fun: Any,
    build: bool = True,
    key_of: Any = None,
    key: str | None = None,
    meta: dict[str, Any] | None = None,
) -> Any | None:
    """``fun`` as a compiled :func:`casadi.external`, from the cache or freshly built; ``None`` if unavailable.

    Parameters
    ----------
    fun : casadi.Function or callable
        The function to compile (its inputs carry every value that may change between runs), or a
        zero-argument callable that builds it (called on a cache miss only; then ``key_of`` or ``key`` is
        required).
    build : bool
        Compile on a cache miss; ``False`` only looks the library up.
    key_of : casadi.Function, optional
        A smaller function that determines ``fun`` (``fun`` is built from it by a fixed recipe): the cache key
        is taken from its source, so a hit needs neither ``fun`` nor its source. The recipe must be part of
        ``fun``'s name (a new recipe, a new name).
    key : str, optional
        A :func:`structure_key` that determines ``fun`` (takes precedence over ``key_of``): a hit needs no
        CasADi function at all. The library's name is part of the key.
    meta : dict, optional
        JSON-able facts about ``fun`` stored next to its library when it is built (read with
        :func:`library_meta`); with ``meta``, a library without them counts as missing.

    Returns
    -------
    casadi.Function or None
        The loaded library's function (same name, inputs and outputs as ``fun``), or ``None`` when it is not
        cached and ``build`` is false, when no compiler is found, or when the build fails (then a
        :class:`CompileWarning` is issued, once per process).
    """
    import casadi as ca

    command = compiler()
    if command is None:
        if build:
            _warn_once("no C compiler (cc, gcc or $CC) found: the closed loop runs interpreted (slower)")
        return None
    name = fun.name() if isinstance(fun, ca.Function) else getattr(fun, "__name__", "")
    source: str | None = None
    if key is not None:
        full_key = source_key(name + "\0structure\0" + key, command)
    elif key_of is not None:
        full_key = source_key(f"{name}\0{generate(key_of)}", command)
    else:
        source = generate(fun)
        full_key = source_key(source, command)
    folder = cache_dir()
    target = _library(name, full_key)
    problem = _damage(target, full_key, meta is not None)
    if problem is not None and problem != "missing":
        _warn_once(f"the cached library {target} {problem}: {_fate(build)}")
    for attempt in range(2):  # a library that does not load or does not match its record is rebuilt once
        if problem is not None:
            if not build:
                return None
            if source is None:
                built = fun if isinstance(fun, ca.Function) else fun()
                if built.name() != name:
                    raise ValueError(f"the built function is named {built.name()!r}, expected {name!r}")
                source = generate(built)
            error = _build(source, command, folder, target, meta, full_key)
            if error is not None:
                _warn_once(f"compiling the closed loop failed ({error}): it runs interpreted (slower)")
                return None
        try:
            loaded = ca.external(name, str(target))
        except RuntimeError as exc:
            text = str(exc).strip().splitlines()
            problem = f"does not load ({text[-1] if text else 'unknown error'})"
        else:
            problem = _signature_mismatch(loaded, target, fun if isinstance(fun, ca.Function) else None)
            if problem is None:
                return loaded
        if attempt == 0:
            _warn_once(f"the cached library {target} {problem}: {_fate(build)}")
    _warn_once(f"the library {target} {problem} after a rebuild: the closed loop runs interpreted (slower)")
    return None


def _fate(build: bool) -> str:
    return "rebuilt" if build else "not used (rebuilt when the loop is compiled)"


#: The key of a library's build record in its ``.json`` (beside the caller's ``meta`` facts).
RECORD = "_library"


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        while block := handle.read(2**20):
            digest.update(block)
    return digest.hexdigest()


def _damage(target: Path, full_key: str, need_meta: bool) -> str | None:
    """Why the cached ``target`` may not be loaded (``"missing"`` when it is not there), or None.

    The build record (:data:`RECORD`, written by :func:`_build`) gives the key the library was built for, its size
    and its SHA-256: a truncated file (which would kill the process with SIGBUS when called), a library copied
    from another key, or one whose record is lost is never loaded.
    """
    if not target.is_file():
        return "missing"
    meta = library_meta(target)
    record = meta.get(RECORD) if meta is not None else None
    if not isinstance(record, dict):
        return "has no build record (size, hash)"
    try:
        size = target.stat().st_size
        if record.get("key") != full_key:
            return "was built for another key"
        if record.get("size") != size:
            return f"is {size} bytes, {record.get('size')} when built (truncated or replaced)"
        if record.get("sha256") != _sha256(target):
            return "does not match the SHA-256 recorded when it was built"
    except OSError as exc:
        return f"cannot be read ({exc.strerror})"
    if need_meta and not any(k != RECORD for k in meta or {}):
        return "has no facts of its function"
    return None


def _sizes(fun: Any) -> dict[str, list[list[int]]]:
    """Input and output sizes of a CasADi function: its signature as the build record keeps it."""
    return {
        "in": [[int(fun.size1_in(i)), int(fun.size2_in(i))] for i in range(fun.n_in())],
        "out": [[int(fun.size1_out(i)), int(fun.size2_out(i))] for i in range(fun.n_out())],
    }


def _signature_mismatch(loaded: Any, target: Path, expected: Any) -> str | None:
    """Why the loaded library's function is not the one recorded (or not ``expected``'s signature), or None."""
    have = _sizes(loaded)
    meta = library_meta(target) or {}
    recorded = (meta.get(RECORD) or {}).get("signature")
    if recorded is not None and recorded != have:
        return f"has the signature {have}, {recorded} when built"
    if expected is not None and _sizes(expected) != have:
        return f"has the signature {have}, the function asked for {_sizes(expected)}"
    return None


def library_path(name: str, key: str) -> Path | None:
    """Where :func:`compiled` keeps the library of ``name`` under a :func:`structure_key`; ``None`` without a
    compiler."""
    command = compiler()
    if command is None:
        return None
    return _library(name, source_key(name + "\0structure\0" + key, command))


def _library(name: str, full_key: str) -> Path:
    return cache_dir() / f"{name}_{full_key[:32]}.so"


def library_meta(library: Path) -> dict[str, Any] | None:
    """The ``meta`` stored with the compiled ``library`` (``compiled(..., meta=...)``), or ``None`` if absent."""
    import json

    try:
        data = json.loads(library.with_suffix(".json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _run_compiler(args: list[str]) -> subprocess.CompletedProcess:
    """``args`` in a process group of their own; on :data:`BUILD_TIMEOUT` the whole group is killed.

    ``cc`` runs its stages (``cc1``, ``as``, ``ld``) as child processes: killing ``cc`` alone on a time-out, as
    :func:`subprocess.run` does, left ``cc1`` compiling on.
    """
    import signal

    with subprocess.Popen(
        args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    ) as proc:
        try:
            out, err = proc.communicate(timeout=BUILD_TIMEOUT)
        except subprocess.TimeoutExpired:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except OSError:
                pass
            proc.communicate()
            raise
        return subprocess.CompletedProcess(args, proc.returncode, out, err)


def _build(
    source: str,
    command: list[str],
    folder: Path,
    target: Path,
    meta: dict[str, Any] | None = None,
    full_key: str | None = None,
) -> str | None:
    """Compile ``source`` into ``target`` through a private temporary name; the error text, or ``None``.

    The ``.json`` beside the library holds ``meta`` and the build record (:data:`RECORD`: the key, the size, the
    SHA-256 and the function's signature) that :func:`compiled` checks before it loads the library.
    """
    try:
        folder.mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(dir=folder, prefix=".build-"))
    except OSError as exc:
        return f"cache folder {folder}: {exc.strerror}"
    try:
        src = work / "loop.c"
        lib = work / target.name
        src.write_text(source, encoding="utf-8")
        try:
            proc = _run_compiler([*command, *FLAGS, str(src), "-o", str(lib)])
        except (OSError, subprocess.TimeoutExpired) as exc:
            return f"{command[0]}: {exc}"
        if proc.returncode != 0 or not lib.is_file():
            lines = (proc.stderr or proc.stdout or "").strip().splitlines()
            return f"{command[0]} exited with status {proc.returncode}" + (f": {lines[-1][:160]}" if lines else "")
        os.chmod(lib, 0o755)
        import json

        import casadi as ca

        try:  # the signature from the fresh library itself, before it is in place
            signature = _sizes(ca.external(target.stem.rsplit("_", 1)[0], str(lib)))
        except RuntimeError as exc:
            return f"the built library does not load ({str(exc).strip().splitlines()[-1:]})"
        record = {"key": full_key, "size": lib.stat().st_size, "sha256": _sha256(lib), "signature": signature}
        facts = work / "meta.json"  # before the library: a library in place always has its record
        facts.write_text(json.dumps({**(meta or {}), RECORD: record}, sort_keys=True), encoding="utf-8")
        os.replace(facts, target.with_suffix(".json"))
        os.replace(lib, target)  # atomic: a concurrent build of the same key writes the same bytes
        return None
    except OSError as exc:
        return f"cache folder {folder}: {exc.strerror}"
    finally:
        shutil.rmtree(work, ignore_errors=True)


# ----------------------------------------------------------------------------------- numbers into symbols
class NotParametric(TypeError):
    """An object holds a value :func:`parametrise` cannot lift (an unknown type, or code that branches on it)."""


def parametrise(obj: Any, sym: Any) -> tuple[Any, Any, list[float], list[Any]]:
    """A copy of ``obj`` whose floats are CasADi symbols, its structure signature, the floats and the symbols.

    Walks dataclasses, plain objects (their ``__dict__``), tuples, lists and dicts. A float that is finite and
    non-zero becomes a fresh symbol of type ``sym`` (``casadi.SX``); zeros, infinities and NaN stay numbers
    (code may test them: ``limit == inf``, a zero friction dropping a term) and go into the signature, as do
    ints, bools, strings, ``None``, numpy arrays (by their bytes) and callables (by identity). Two objects
    with equal signatures differ only in their lifted floats, so an expression built from the copy serves
    both with the floats as inputs. Frozen dataclasses are copied without ``__init__`` (their validation runs
    on numbers, not symbols); cached properties are dropped from the copy.

    Parameters
    ----------
    obj : object
        Parameters, controller, or a tuple of them.
    sym : type
        ``casadi.SX`` (or ``casadi.MX``).

    Returns
    -------
    copy : object
        ``obj`` with symbols in place of the lifted floats.
    signature : hashable
        Everything in ``obj`` but the lifted floats (the structure).
    values : list of float
        The lifted floats, in walk order.
    symbols : list
        Their symbols, same order.

    Raises
    ------
    NotParametric
        For an object of a type the walk does not know.

    Examples
    --------
    >>> import casadi as ca
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class P:
    ...     a: float
    ...     b: float
    ...     mode: str
    >>> copy, sig, values, symbols = parametrise(P(2.5, 0.0, "x"), ca.SX)
    >>> values, copy.b, copy.mode, str(copy.a)
    ([2.5], 0.0, 'x', 'c0')
    >>> parametrise(P(7.0, 0.0, "x"), ca.SX)[1] == sig
    True
    """
    values: list[float] = []
    symbols: list[Any] = []
    copy, signature = _walk(obj, sym, values, symbols, 0)
    return copy, signature, values, symbols


def _walk(obj: Any, sym: Any, values: list[float], symbols: list[Any], depth: int) -> tuple[Any, Any]:
    import copy as _copy
    import dataclasses
    import math
    import types

    import numpy as np

    if depth > 20:
        raise NotParametric("object nesting deeper than 20 levels")
    if obj is None or isinstance(obj, (bool, int, str, bytes)) and not isinstance(obj, np.floating):
        return obj, (type(obj).__name__, obj)
    if isinstance(obj, (float, np.floating)):
        value = float(obj)
        if value == 0.0 or not math.isfinite(value):
            return obj, ("float", repr(value))
        s = sym.sym(f"c{len(values)}")
        values.append(value)
        symbols.append(s)
        return s, "float"
    if isinstance(obj, np.ndarray):
        return obj, ("array", obj.dtype.str, obj.shape, obj.tobytes())
    if isinstance(obj, (types.FunctionType, types.BuiltinFunctionType, types.MethodType, type, types.ModuleType)):
        return obj, ("object", obj)
    if isinstance(obj, (tuple, list)):
        pairs = [_walk(v, sym, values, symbols, depth + 1) for v in obj]
        items = [p[0] for p in pairs]
        sig = (type(obj), tuple(p[1] for p in pairs))
        if isinstance(obj, list):
            return items, sig
        if hasattr(obj, "_fields"):  # a named tuple
            return type(obj)(*items), sig
        return tuple(items), sig
    if isinstance(obj, dict):
        keys = list(obj)
        pairs = [_walk(obj[k], sym, values, symbols, depth + 1) for k in keys]
        return dict(zip(keys, (p[0] for p in pairs), strict=True)), (
            "dict",
            tuple(zip(keys, (p[1] for p in pairs), strict=True)),
        )
    if dataclasses.is_dataclass(obj) and hasattr(obj, "__dict__"):
        names = [f.name for f in dataclasses.fields(obj)]
        new = _copy.copy(obj)
        for extra in set(vars(new)) - set(names):  # cached properties computed from numbers
            del vars(new)[extra]
        sigs = []
        for name in names:
            value, s = _walk(getattr(obj, name), sym, values, symbols, depth + 1)
            object.__setattr__(new, name, value)
            sigs.append((name, s))
        return new, (type(obj), tuple(sigs))
    if hasattr(obj, "__dict__") and not callable(obj):
        new = _copy.copy(obj)
        sigs = []
        for name, value in sorted(vars(obj).items()):
            if name == "_state":  # a Controller's run-time state: not used by its law
                continue
            v, s = _walk(value, sym, values, symbols, depth + 1)
            object.__setattr__(new, name, v)
            sigs.append((name, s))
        return new, (type(obj), tuple(sigs))
    raise NotParametric(f"cannot lift the numbers out of a {type(obj).__name__}")


class symbols_only:  # noqa: N801 - used as a context manager, reads like a statement
    """While active, ``float()`` and ``int()`` of a non-constant CasADi SX raise :class:`NotParametric`.

    CasADi turns a symbol into ``nan`` under ``float()`` (so ``math.sqrt(symbol)`` silently gives ``nan``); a
    formula that needs a number, not a symbol, must fail loudly while :func:`parametrise`'d copies are
    evaluated.
    """

    def __enter__(self) -> symbols_only:
        import casadi as ca

        self._saved = {name: ca.SX.__dict__.get(name) for name in ("__float__", "__int__")}
        to_float, to_int = self._saved["__float__"], self._saved["__int__"]

        def refuse(expr: Any) -> None:
            if not expr.is_constant():
                raise NotParametric("a formula turned a parameter into a number (float() of a symbol)")

        def as_float(expr: Any) -> Any:
            refuse(expr)
            return to_float(expr)  # type: ignore[misc]

        def as_int(expr: Any) -> Any:
            refuse(expr)
            return to_int(expr)  # type: ignore[misc]

        ca.SX.__float__ = as_float  # type: ignore[method-assign]
        ca.SX.__int__ = as_int  # type: ignore[method-assign]
        return self

    def __exit__(self, *exc: object) -> None:
        import casadi as ca

        for name, value in self._saved.items():
            if value is None:
                delattr(ca.SX, name)
            else:
                setattr(ca.SX, name, value)
