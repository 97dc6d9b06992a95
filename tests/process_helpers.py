"""A snippet of Python run in a fresh interpreter (this one's): what a test of imports, forks
and environment variables needs, since the test process has imported everything already."""

from __future__ import annotations

import subprocess
import sys
from typing import Any


def run_python(
    code: str, *args: object, timeout: float = 120, **kwargs: Any
) -> subprocess.CompletedProcess[str]:
    """``python -c code args...``, its output captured as text; ``kwargs`` go to
    ``subprocess.run`` (``env``, ``cwd``). Asserts nothing: the caller reads the return code
    and the output."""
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, **kwargs)  # fmt: skip
