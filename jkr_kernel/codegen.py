"""Compile-time specialisation: one generated, disk-cached kernel module per effect set.

``kernel_for(spec)`` writes a copy of ``_kernel_template.py`` whose ``# <<spec>>`` block holds the
spec's flags and contact-table column offsets as module constants, imports it under its own
module name and returns it. Numba treats module globals as compile-time constants and prunes the
branches of disabled effects before typing, so e.g. a no-rolling kernel contains no rolling code
(its rolling helpers are never even compiled) and its contact table has no rolling columns.

The generated files live in a cache directory (``$JKR_KERNEL_CACHE_DIR``, else
``~/.cache/jkr_kernel``, else the system temp dir); numba's ``cache=True`` stores the machine
code beside them (``__pycache__``) for later processes. Their names carry a hash of the
generated source and of every ``jkr_kernel`` module it imports, directly or through other
package modules (found by parsing the imports, see :func:`kernel_dependencies`), so editing
the kernel or any helper it reaches, or adding a new helper module, never reuses a stale copy.
"""
from __future__ import annotations

import ast
import hashlib
import importlib.util
import os
import sys
import tempfile
import threading
from pathlib import Path
from types import ModuleType

from .effects import KernelSpec

_HERE = Path(__file__).resolve().parent
_TEMPLATE = _HERE / "_kernel_template.py"
_PACKAGE = "jkr_kernel"
_BEGIN = "# <<spec>>"
_END = "# <</spec>>"
_LOCK = threading.Lock()
_MODULES: dict[str, ModuleType] = {}


def cache_dir() -> Path:
    """Directory holding the generated kernel modules (created if needed)."""
    candidates = []
    env = os.environ.get("JKR_KERNEL_CACHE_DIR")
    if env:
        candidates.append(Path(env))
    candidates.append(Path.home() / ".cache" / "jkr_kernel")
    candidates.append(Path(tempfile.gettempdir()) / f"jkr_kernel_{os.getuid() if hasattr(os, 'getuid') else 'u'}")
    for c in candidates:
        try:
            c.mkdir(parents=True, exist_ok=True)
            probe = c / ".probe"
            probe.write_text("ok")
            probe.unlink()
            return c
        except OSError:
            continue
    raise OSError("no writable cache directory for generated jkr_kernel modules")


def spec_block(spec: KernelSpec) -> str:
    """The constants block substituted into the template for ``spec``."""
    lay = spec.layout()
    flags = {
        "HERTZ": spec.hertz, "ROLLING": spec.rolling, "SLIDING": spec.sliding,
        "TWISTING": spec.twisting, "DAMPING": spec.damping, "GRAVITY": spec.gravity,
        "POINTERS": spec.pointers, "HISTORY": spec.history, "TORQUES": spec.torques,
        "WALL": spec.wall, "WALL_FRICTION": spec.wall_friction,
        "BREAK_LOAD": spec.load_breaking,
    }
    lines = [_BEGIN, f"# generated for {spec.key}"]
    lines += [f"{k} = {bool(v)}" for k, v in flags.items()]
    for name in ("F", "Y", "TI", "TJ", "N1", "N2", "PHI", "XI", "FD", "FT", "TT", "EBRK", "DF",
                 "DR", "DS", "DT", "DD"):
        lines.append(f"C_{name} = {lay.get(name, -1)}")
    lines.append(f"NC = {lay['NC']}")
    wl = spec.wall_layout()
    for name in ("FD", "DD", "XI", "FT", "TT", "DS", "EB", "IN"):
        lines.append(f"WS_{name} = {wl.get(name, -1)}")
    lines.append(f"WC = {wl['WC']}")
    lines.append(_END)
    return "\n".join(lines)


def generated_source(spec: KernelSpec) -> str:
    """Full source text of the generated module for ``spec``."""
    text = _TEMPLATE.read_text()
    a = text.index("\n" + _BEGIN + "\n") + 1
    b = text.index("\n" + _END + "\n") + 1 + len(_END)
    return text[:a] + spec_block(spec) + text[b:]


def _imported_modules(source: str, package_dir: Path) -> set[str]:
    """Names of the package modules (files ``package_dir/<name>.py``) that ``source`` imports:
    ``from jkr_kernel.X import ...``, ``import jkr_kernel.X``, ``from jkr_kernel import X``
    and the relative forms ``from .X import ...``, ``from . import X``; imports inside
    functions included."""
    found: set[str] = set()

    def add(dotted: str) -> None:
        head = dotted.split(".")[0]
        if head and (package_dir / f"{head}.py").exists():
            found.add(head)

    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith(_PACKAGE + "."):
                    add(alias.name[len(_PACKAGE) + 1:])
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level == 0 and module.startswith(_PACKAGE + "."):
                add(module[len(_PACKAGE) + 1:])
            elif node.level == 1 and module:
                add(module)
            elif (node.level == 0 and module == _PACKAGE) or (node.level == 1 and not module):
                for alias in node.names:
                    add(alias.name)
    return found


def kernel_dependencies(source: str, package_dir: Path = _HERE) -> list[Path]:
    """The package modules that kernel ``source`` depends on: those it imports and,
    transitively, those they import (sorted by name)."""
    seen: set[str] = set()
    todo = sorted(_imported_modules(source, package_dir))
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        todo += sorted(_imported_modules((package_dir / f"{name}.py").read_text(), package_dir)
                       - seen)
    return [package_dir / f"{name}.py" for name in sorted(seen)]


def source_digest(source: str, package_dir: Path = _HERE) -> str:
    """Cache key of a generated kernel: a hash of its source and of the name and text of
    every package module it depends on (:func:`kernel_dependencies`)."""
    h = hashlib.sha256(source.encode())
    for path in kernel_dependencies(source, package_dir):
        h.update(b"\0" + path.name.encode() + b"\0")
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def kernel_for(spec: KernelSpec) -> ModuleType:
    """Return the compiled-kernel module for ``spec`` (one module object per spec)."""
    with _LOCK:
        mod = _MODULES.get(spec.key)
        if mod is not None:
            return mod
        src = generated_source(spec)
        tag = source_digest(src)
        d = cache_dir()
        path = d / f"jkrk_{spec.key}_{tag}.py"
        if not path.exists():
            tmp = d / f".{path.name}.{os.getpid()}.tmp"
            tmp.write_text(src)
            os.replace(tmp, path)
        name = f"jkr_kernel._generated_{spec.key}_{tag}"
        module_spec = importlib.util.spec_from_file_location(name, path)
        assert module_spec is not None and module_spec.loader is not None
        mod = importlib.util.module_from_spec(module_spec)
        sys.modules[name] = mod
        module_spec.loader.exec_module(mod)
        mod.SPEC = spec
        _MODULES[spec.key] = mod
        return mod
