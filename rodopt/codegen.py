"""Generated C for CasADi Functions, compiled once and kept in a disk cache.

A library is named by a hash of its key, the CasADi version and the source files whose code
defines the functions, under ``$RODOPT_CACHE`` (default ``~/.cache/rodopt``). Loading a cached
library costs about a millisecond; compiling it, about a second. The library is moved into
place in one step, so a concurrent process sees all of it or none.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import casadi as ca

if TYPE_CHECKING:
    from collections.abc import Callable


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


def compile_library(functions: list[ca.Function], target: Path) -> None:
    """Generate C for ``functions`` with CasADi's code generator and compile it with $CC (else
    cc, else gcc) into the shared library ``target``; CompileError without a compiler or when
    it fails."""
    compiler = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if compiler is None:
        raise CompileError("no C compiler found (set CC)")
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        gen = ca.CodeGenerator("lib.c", {"with_header": False})
        for fn in functions:
            gen.add(fn)
        gen.generate(tmp + os.sep)
        so = Path(tmp) / "lib.so"
        try:
            subprocess.run([compiler, "-O2", "-fPIC", "-shared", str(Path(tmp) / "lib.c"), "-o", str(so), "-lm"],
                           check=True, capture_output=True)
        except (OSError, subprocess.CalledProcessError) as e:
            raise CompileError(f"the C compiler failed: {str(e).splitlines()[0]}") from None
        names = Path(tmp) / "lib.names"
        names.write_text(" ".join(fn.name() for fn in functions))
        os.replace(names, target.with_suffix(".names"))
        os.replace(so, target)


def load(names: list[str], library: Path) -> dict[str, ca.Function]:
    """The functions ``names`` of a compiled library, as CasADi external functions."""
    return {name: ca.external(name, str(library)) for name in names}


def cached(prefix: str, key: str, sources: list[Path], build: Callable[[], list[ca.Function]]) -> dict[str, ca.Function]:
    """The functions ``build()`` returns (a list), from the cache or compiled into it now."""
    path = library_path(prefix, key, sources)
    names = path.with_suffix(".names")
    if not (path.exists() and names.exists()):
        compile_library(build(), path)
    return load(names.read_text().split(), path)
