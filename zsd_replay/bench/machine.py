"""A description of the machine a benchmark ran on, so that figures can be read in context."""

from __future__ import annotations

import os
import platform
from dataclasses import asdict, dataclass
from typing import Any

import cv2
import numpy as np

__all__ = ["MachineInfo", "describe_machine"]


@dataclass(frozen=True, slots=True)
class MachineInfo:
    """CPU, cores, memory and the versions that matter for speed."""

    cpu: str
    cores: int
    memory_gib: float
    system: str
    python: str
    numpy: str
    opencv: str
    opencv_threads: int

    def to_json(self) -> dict[str, Any]:
        """The JSON form."""
        return asdict(self)

    def one_line(self) -> str:
        """One readable line."""
        return (
            f"{self.cpu}, {self.cores} cores, {self.memory_gib:.0f} GiB, {self.system}, "
            f"Python {self.python}, OpenCV {self.opencv} ({self.opencv_threads} threads)"
        )


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.lower().startswith(("model name", "hardware", "cpu model")):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _memory_gib() -> float:
    try:
        pages = os.sysconf("SC_PHYS_PAGES")
        size = os.sysconf("SC_PAGE_SIZE")
        return pages * size / 2**30
    except (ValueError, OSError, AttributeError):
        return 0.0


def describe_machine() -> MachineInfo:
    """Describe this machine."""
    return MachineInfo(
        cpu=_cpu_model(),
        cores=os.cpu_count() or 1,
        memory_gib=_memory_gib(),
        system=f"{platform.system()} {platform.release()} {platform.machine()}",
        python=platform.python_version(),
        numpy=np.__version__,
        opencv=cv2.__version__,
        opencv_threads=cv2.getNumThreads(),
    )
