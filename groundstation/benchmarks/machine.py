"""The machine a benchmark ran on, for its JSON: every figure names its CPU."""

import platform
from pathlib import Path


def cpu_model() -> str:
    """The CPU's model name (lscpu's, from /proc/cpuinfo), else the platform's."""
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()
