"""Where a result came from: the package (version, git commit) and the machine.

Ground floor (imports only :mod:`exo_pin._version`; the libraries it names are imported when
asked). Training sidecars record :func:`package_provenance`; the benchmark and the recipes
record :func:`machine_info`.
"""

from __future__ import annotations

import os
import platform
import subprocess
from pathlib import Path

from .._version import __version__

__all__ = ["package_provenance", "machine_info"]


def package_provenance() -> dict:
    """The package version and, when it runs from its own git checkout, the commit (``+dirty``
    with uncommitted changes). An installed copy (site-packages) records no commit, even inside
    somebody else's repository.

    Returns
    -------
    dict
        ``version`` and ``commit`` (``None`` where there is none).
    """
    root = Path(__file__).resolve().parents[2]  # exo_pin/util/provenance.py -> the checkout
    commit = None
    try:
        top = subprocess.run(["git", "-C", str(root), "rev-parse", "--show-toplevel"], capture_output=True, text=True,
                             timeout=10)
        ours = top.returncode == 0 and Path(top.stdout.strip()).resolve() == root and (root / "pyproject.toml").is_file()
        out = ours and subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                                      timeout=10)
        if out and out.returncode == 0:
            commit = out.stdout.strip()
            dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                                   capture_output=True, text=True, timeout=10)
            if dirty.returncode == 0 and dirty.stdout.strip():
                commit += "+dirty"
    except (OSError, subprocess.SubprocessError):
        pass
    return {"version": __version__, "commit": commit}


def machine_info() -> dict:
    """CPU model, cores, threads and library versions.

    Returns
    -------
    dict
        ``cpu``, ``cores``, ``torch_threads``, ``cuda`` (the GPU's name or ``None``), and the
        versions of ``python``, ``numpy``, ``pinocchio``, ``torch``, ``onnxruntime`` and ``numba``.
    """
    from importlib.metadata import version

    import numpy as np
    import onnxruntime
    import pinocchio as pin
    import torch

    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    cuda = torch.cuda.get_device_name(0) if torch.cuda.is_available() else None
    return {"cpu": cpu, "cores": os.cpu_count(), "torch_threads": torch.get_num_threads(), "cuda": cuda,
            "python": platform.python_version(), "numpy": np.__version__, "pinocchio": pin.__version__,
            "torch": torch.__version__, "onnxruntime": onnxruntime.__version__, "numba": version("numba")}
