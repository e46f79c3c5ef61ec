"""The generated kernel's cache key follows every package module the kernel depends on."""
from __future__ import annotations

import shutil
from pathlib import Path

import jkr_kernel
from jkr_kernel import Effects, Material
from jkr_kernel.codegen import generated_source, kernel_dependencies, source_digest

PACKAGE = Path(jkr_kernel.__file__).resolve().parent


def _copy_package(tmp_path: Path) -> Path:
    dst = tmp_path / "jkr_kernel"
    dst.mkdir()
    for src in PACKAGE.glob("*.py"):
        shutil.copy(src, dst / src.name)
    return dst


def _source() -> str:
    return generated_source(Effects().kernel_key(Material.ice(), gravity=False))


def test_dependencies_are_the_imported_modules_and_theirs(tmp_path):
    pkg = _copy_package(tmp_path)
    src = _source()
    names = {p.name for p in kernel_dependencies(src, pkg)}
    assert {"contact_jkr.py", "tangential.py", "neighbors.py", "params.py"} <= names
    assert "simulation.py" not in names and "codegen.py" not in names
    # a module reached only through another dependency counts too
    (pkg / "deep_helper.py").write_text("X = 1\n")
    (pkg / "tangential.py").write_text((pkg / "tangential.py").read_text()
                                       + "\ndef _late():\n    from .deep_helper import X\n")
    assert "deep_helper.py" in {p.name for p in kernel_dependencies(src, pkg)}


def test_key_changes_with_any_dependency_text(tmp_path):
    pkg = _copy_package(tmp_path)
    src = _source()
    key = source_digest(src, pkg)
    assert source_digest(src, pkg) == key                  # deterministic
    (pkg / "simulation.py").write_text("# not imported by the kernel\n")
    assert source_digest(src, pkg) == key
    tangential = pkg / "tangential.py"
    tangential.write_text(tangential.read_text() + "\n# edited\n")
    edited = source_digest(src, pkg)
    assert edited != key
    # a new helper module the template starts to import changes the key, and so does its text
    (pkg / "new_helper.py").write_text("def f():\n    return 1\n")
    with_helper = src.replace("import math\n", "import math\nfrom jkr_kernel.new_helper import f\n", 1)
    k1 = source_digest(with_helper, pkg)
    assert k1 != source_digest(src, pkg)
    (pkg / "new_helper.py").write_text("def f():\n    return 2\n")
    assert source_digest(with_helper, pkg) != k1
