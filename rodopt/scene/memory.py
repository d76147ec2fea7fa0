"""What a mesh will cost in memory, known before anything is built, and what the machine has.

A solve of N elements holds the CasADi graph of the mapped element functions, the sparse
Jacobian and block-tridiagonal Hessian, Ipopt's vectors and MUMPS's factor, then the
stability analysis and the Hamiltonian cross-check. Measured peak resident memory of
``rodopt.solve`` on a clamped-clamped rod (scripts/bench_memory.py): 247 MiB at 10,000
elements and 606 MiB at 40,000, 12.3 KiB per element above 125 MiB. The estimate takes 16
KiB per element (a margin for other scenes' fill-in) on top of what is yet to be imported.

The memory available is the least of: the address-space limit (RLIMIT_AS, ``ulimit -v``)
less what the process already maps, the cgroup's limit less its usage (v2 ``memory.max``,
v1 ``memory.limit_in_bytes``), and the kernel's MemAvailable.
"""

from __future__ import annotations

import os
import resource
from dataclasses import dataclass
from pathlib import Path

BYTES_PER_ELEMENT = 16 * 1024
BASE_BYTES = 512 * 1024**2  # CasADi, Ipopt, SciPy and the report, where not yet imported
CHECK_FROM = 64 * 1024**2  # below this a mesh is not worth reading the OS's limits for


def estimate(elements: int) -> int:
    """Bytes a run on this many elements may need (an upper estimate)."""
    return BASE_BYTES + BYTES_PER_ELEMENT * int(elements)


@dataclass(frozen=True)
class Available:
    """The memory a run may use: bytes (None where no limit could be read) and where that figure came
    from."""
    bytes: int | None  # None: no limit could be read
    source: str


def _read_int(path: str) -> int | None:
    try:
        text = Path(path).read_text().strip()
    except OSError:
        return None
    if not text or text == "max":
        return None
    try:
        return int(text)
    except ValueError:
        return None


def _status_kib(key: str) -> int | None:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def _meminfo_available() -> int | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


_UNLIMITED_CGROUP = 1 << 60  # cgroup v1 reports "no limit" as a huge page-aligned number


def _cgroup_available() -> int | None:
    for limit_path, usage_path in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                                   ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                                    "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        limit = _read_int(limit_path)
        if limit is None or limit >= _UNLIMITED_CGROUP:
            continue
        usage = _read_int(usage_path) or 0
        return max(0, limit - usage)
    return None


def available() -> Available:
    """The memory this process can still use, and which limit sets it."""
    found: list[tuple[int, str]] = []
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        mapped = _status_kib("VmSize") or 0
        found.append((max(0, soft - mapped), "the address-space limit (ulimit -v)"))
    cg = _cgroup_available()
    if cg is not None:
        found.append((cg, "the cgroup memory limit"))
    mem = _meminfo_available()
    if mem is not None:
        found.append((mem, "MemAvailable in /proc/meminfo"))
    if os.environ.get("RODOPT_MEMORY_LIMIT"):  # a cap the user sets for rodopt alone, in bytes
        try:
            found.append((int(float(os.environ["RODOPT_MEMORY_LIMIT"])), "RODOPT_MEMORY_LIMIT"))
        except ValueError:
            pass
    if not found:
        return Available(None, "no limit readable")
    b, source = min(found)
    return Available(b, source)


def gib(n: float) -> str:
    """n bytes as text in GiB (MiB below one GiB), three digits."""
    return f"{n / 1024**3:.3g} GiB" if n >= 1024**3 else f"{n / 1024**2:.3g} MiB"


def shortfall(elements: int) -> str | None:
    """Why a mesh of this many elements will not fit, or None when it will (or is small)."""
    need = estimate(elements)
    if need - BASE_BYTES < CHECK_FROM:
        return None
    have = available()
    if have.bytes is None or need <= have.bytes:
        return None
    fits = max(0, (have.bytes - BASE_BYTES) // BYTES_PER_ELEMENT)
    return (f"{elements} elements need about {gib(need)} ({BYTES_PER_ELEMENT // 1024} KiB per element), more than "
            f"the {gib(have.bytes)} available ({have.source}); at most about {fits} elements fit")
