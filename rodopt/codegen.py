"""Generated C for CasADi Functions, compiled once and kept in a disk cache.

A library is named by a hash of its key, the CasADi version and the source files whose code
defines the functions, under ``$RODOPT_CACHE`` (default ``~/.cache/rodopt``). Loading a cached
library costs about a millisecond; compiling it, about a second. The library is moved into
place in one step, so a concurrent process sees all of it or none.
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING

import casadi as ca

if TYPE_CHECKING:
    from collections.abc import Callable


log = logging.getLogger("rodopt.codegen")

SAY_AFTER = 1.0  # seconds: a compile still running then says so, and how long it took at the end


class CompileError(RuntimeError):
    """No C compiler, or it failed."""


def cache_dir() -> Path:
    """Where compiled libraries are kept: $RODOPT_CACHE, else ~/.cache/rodopt."""
    return Path(os.environ.get("RODOPT_CACHE") or Path.home() / ".cache" / "rodopt")


def library_path(prefix: str, key: str, sources: list[Path]) -> Path:
    """The cached library's path for a layout ``key``: named by a hash of the CasADi version,
    the ``sources`` that generate it and the key, so that any change builds a new one."""
    h = hashlib.sha256(ca.__version__.encode())
    for path in sources:
        h.update(Path(path).read_bytes())
    h.update(key.encode())
    return cache_dir() / f"{prefix}_{h.hexdigest()[:24]}.so"


def _level() -> int:
    """INFO where rodopt's log is shown (the command line sets it up; --quiet hides it), WARNING
    for a library user who configured no logging, so that a long wait is never silent."""
    return logging.INFO if logging.getLogger("rodopt").handlers else logging.WARNING


def _run_compiler(command: list[str], *, what: str, size: int, target: Path) -> None:
    """Run the C compiler; past SAY_AFTER seconds say what is compiled and, at the end, how long it took."""
    t0 = time.perf_counter()
    try:
        proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    except OSError as e:
        raise CompileError(f"the C compiler failed: {str(e).splitlines()[0]}") from None
    said = False
    try:
        out, err = proc.communicate(timeout=SAY_AFTER)
    except subprocess.TimeoutExpired:
        said = True
        log.log(_level(), "compiling %s (%.0f kB of generated C, once: cached in %s) ...", what, size / 1024, target.parent)
        out, err = proc.communicate()
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        first = (err.decode(errors="replace").strip().splitlines() or ["exit status %d" % proc.returncode])[0]
        raise CompileError(f"the C compiler failed: {first}")
    if said:
        log.log(_level(), "compiled %s in %.1f s", what, seconds)


def compile_library(functions: list[ca.Function], target: Path, *, what: str | None = None, extra: str = "") -> None:
    """Generate C for ``functions``, compile it and move the library to ``target``;
    ``what`` names it in the messages of a compile that takes more than a second; ``extra``:
    further C appended to the generated file (loops over the functions, called by ctypes)."""
    compiler = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if compiler is None:
        raise CompileError("no C compiler found (set CC)")
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        so = Path(tmp) / "lib.so"
        source = Path(tmp) / "lib.c"
        if functions:
            gen = ca.CodeGenerator("lib.c", {"with_header": False})
            for fn in functions:
                gen.add(fn)
            gen.generate(tmp + os.sep)
        else:  # C alone (the label's block LDL^T): no CasADi call, so that a label thread makes none
            source.write_text("")
        if extra:
            source.write_text(source.read_text() + "\n" + extra)
        _run_compiler([compiler, "-O2", "-fPIC", "-shared", str(source), "-o", str(so), "-lm"],
                      what=what or ", ".join(fn.name() for fn in functions), size=source.stat().st_size, target=target)
        names = Path(tmp) / "lib.names"
        names.write_text(" ".join(fn.name() for fn in functions))
        os.replace(names, target.with_suffix(".names"))
        os.replace(so, target)


def _library(prefix: str, key: str, sources: list[Path], build: Callable[[], tuple[list[ca.Function], str]], *,
             what: str | None, names: bool) -> Path:
    """The cached library's path, compiled into the cache first where it is not there (or,
    with ``names``, where its list of function names is not: that list is what ``load`` reads)."""
    path = library_path(prefix, key, sources)
    if not (path.exists() and (not names or path.with_suffix(".names").exists())):
        functions, extra = build()
        compile_library(functions, path, what=what or f"the {prefix} functions", extra=extra)
    return path


def cached_source(prefix: str, key: str, sources: list[Path], build: Callable[[], tuple[list[ca.Function], str]], *,
                  what: str | None = None) -> Path:
    """The path of a library of the functions and extra C that ``build()`` returns, from the
    cache or compiled into it now (for ctypes: rodopt.variational.compiled_elements). Its
    caller finds the functions by their C names, so a missing ``.names`` file is no reason to
    compile again."""
    return _library(prefix, key, sources, build, what=what, names=False)


def load(names: list[str], library: Path) -> dict[str, ca.Function]:
    """The functions ``names`` of a compiled library, as CasADi external functions."""
    return {name: ca.external(name, str(library)) for name in names}


def cached(prefix: str, key: str, sources: list[Path], build: Callable[[], list[ca.Function]], *,
           what: str | None = None) -> dict[str, ca.Function]:
    """The functions ``build()`` returns (a list), from the cache or compiled into it now
    (``what`` names them in the messages of a long compile); compiled again where the
    library's ``.names`` file, which says what it holds, is missing."""
    path = _library(prefix, key, sources, lambda: (build(), ""), what=what, names=True)
    return load(path.with_suffix(".names").read_text().split(), path)
