"""Reports a referee can read: one run (variational vs Hamiltonian) or two runs side by side,
as a self-contained HTML file (plots embedded) and as Markdown. Built from saved run
directories only, so that ``rodopt report DIR`` reproduces what ``rodopt run`` wrote.
matplotlib is imported lazily, here and nowhere in the numerics."""

from .write import write_comparison, write_report

__all__ = ["write_comparison", "write_report"]
