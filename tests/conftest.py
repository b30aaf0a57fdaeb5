"""Test configuration: Dr.Jit kernels are cached inside the work tree."""

import os
from pathlib import Path

os.environ.setdefault("DRJIT_CACHE_DIR", str(Path(__file__).resolve().parents[1] / ".drjit-cache"))
