"""Remake the reference images of tests/test_render.py (tests/reference_images/*.png).

Run after an intended change of how rods are drawn, look at the new images, and commit
them:  python scripts/make_reference_images.py
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from render_cases import REFERENCE_DIR, render_case, reference, scenes  # noqa: E402

from rodopt.render import select_backend  # noqa: E402


def main() -> None:
    backend = select_backend()
    REFERENCE_DIR.mkdir(exist_ok=True)
    for name in scenes():
        with tempfile.TemporaryDirectory() as tmp:
            for view, png in render_case(name, Path(tmp)).items():
                shutil.copyfile(png, reference(name, view))
                print(f"wrote {reference(name, view).relative_to(ROOT)}")
    print(f"backend: {backend.label} ({backend.window})")


if __name__ == "__main__":
    main()
