"""Compile the JKR kernel for a large run in a child process, so that the run does not hold
the compiler's memory.

numba compiles a function on its first call and keeps LLVM's working memory for the rest of
the process: a 512,000-grain sitting that had to compile the kernel and its helpers peaked
57-170 MiB (110-350 B per grain) above one that found them in numba's on-disk cache. Before a
large kernel run the engine therefore runs a small copy of the same scene (same kind, material,
effects and structure; a few dozen grains, a short time) to the end in a child process, in a
temporary run root: the child compiles every function the run will call and writes them to
numba's cache, and the run then loads them from there. Where the cache is already warm the
child costs a few seconds. A child that fails costs nothing but its time: the run compiles for
itself, and says so in its warnings. The child is the command line's ``run`` on the small
scene (this module imports nothing of the orchestrator).
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from typing import Any

#: Grains from which a kernel run compiles in a child first (below it the compiler's memory is
#: small beside the run's own, and the child's seconds are not worth it).
WARM_UP_FROM_GRAINS = 20_000
#: Wall-clock limit of the child, s (a cold compile of every kernel variant takes ~2 min).
WARM_UP_TIMEOUT_S = 1800.0


def warm_up(scene_data: dict[str, Any], timeout: float = WARM_UP_TIMEOUT_S) -> tuple[float, str | None]:
    """Run the small scene ``scene_data`` through the kernel in a child process (the command
    line's ``run``, in a temporary run root that is removed afterwards).

    Returns
    -------
    (seconds, problem)
        Wall time of the child, s, and None, or the reason it failed (its last error line).
    """
    import tomli_w

    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="jkr-warm-up-") as root:
        scene = os.path.join(root, "warm-up.toml")
        with open(scene, "w") as fh:
            fh.write(tomli_w.dumps(scene_data))
        argv = [sys.executable, "-m", "orchestrator", "run", scene, "--out", root,
                "--engine", "jkr", "--checkpoint-every", "0", "--no-progress"]
        try:
            out = subprocess.run(argv, capture_output=True, text=True, timeout=timeout,
                                 check=False)   # the environment (caches, threads) inherited
        except (OSError, subprocess.TimeoutExpired) as err:
            return time.perf_counter() - t0, f"the compile child did not finish: {err}"
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        lines = [ln for ln in (out.stderr or "").splitlines() if ln.strip()]
        return wall, f"the compile child exited {out.returncode}: {lines[-1] if lines else '?'}"
    return wall, None
