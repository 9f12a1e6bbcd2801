"""numba's cache directory follows kneesim's source, so stale kernels are never loaded."""

import os
import subprocess
import sys

from kneesim._cache import PACKAGE_ROOT, compiled_sources, source_digest


def package(tmp_path):
    """A fake package: a compiled module importing a constants module, and a plain one."""
    root = tmp_path / "kneesim"
    (root / "sub").mkdir(parents=True)
    (root / "__init__.py").write_text("")
    (root / "kernel.py").write_text("import numba\nfrom kneesim.sub.tables import K\n")
    (root / "sub" / "__init__.py").write_text("")
    (root / "sub" / "tables.py").write_text("K = 1.0\n")
    (root / "cli.py").write_text("from kneesim.kernel import K\n")
    return root


def test_digest_follows_the_compiled_code_and_what_it_imports(tmp_path):
    root = package(tmp_path)
    found = [p.relative_to(root).as_posix() for p in compiled_sources(root)]
    assert found == ["kernel.py", "sub/tables.py"]
    first = source_digest(root)
    assert source_digest(root) == first
    (root / "sub" / "tables.py").write_text("K = 2.0\n")  # a constant the kernel uses
    assert source_digest(root) != first
    (root / "sub" / "tables.py").write_text("K = 1.0\n")
    assert source_digest(root) == first
    (root / "cli.py").write_text("# the command line changed\n")  # not compiled code
    assert source_digest(root) == first


def test_the_real_kernel_sources_are_covered():
    names = {p.relative_to(PACKAGE_ROOT).as_posix() for p in compiled_sources()}
    assert {"model/kernel.py", "model/integrate.py", "forces/contact.py",
            "forces/viscoelastic.py", "solvers/rosenbrock23.py"} <= names
    assert "cli.py" not in names


def run_python(code, env):
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, check=True).stdout.strip()  # fmt: skip


KERNEL_PATHS = """
import os, sys, kneesim
assert "numba" not in sys.modules and "NUMBA_CACHE_DIR" not in os.environ
from kneesim.model import integrate
import numba
from numba.core import caching
kernels = [v for v in vars(integrate).values() if getattr(v, "_cache", None) is not None
           and hasattr(v._cache, "_cache_path")]
print(kernels[0]._cache._cache_path)
print(numba.config.CACHE_DIR or "-", os.environ.get("NUMBA_CACHE_DIR", "-"))
"""


def test_kneesim_kernels_are_cached_in_the_platform_directory_keyed_by_version(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    path, settings = run_python(KERNEL_PATHS, env).splitlines()
    from kneesim import __version__

    expected = tmp_path / "kneesim" / f"numba-{__version__}-{source_digest()}"
    assert path.startswith(str(expected) + os.sep)
    assert settings == "- -"  # numba's own settings and the environment are untouched


def test_other_numba_code_keeps_numbas_own_cache(tmp_path):
    module = tmp_path / "mine.py"
    module.write_text("import numba\n@numba.njit(cache=True)\ndef f(x):\n    return x + 1\n")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path / "xdg")
    env["PYTHONPATH"] = str(tmp_path)
    code = "import kneesim, mine; print(mine.f._cache._cache_path)"
    assert run_python(code, env) == str(tmp_path / "__pycache__")


def test_a_user_cache_directory_is_respected(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "mine")}
    path, _ = run_python(KERNEL_PATHS.replace('and "NUMBA_CACHE_DIR" not in os.environ', ""),
                         env).splitlines()  # fmt: skip
    assert path.startswith(str(tmp_path / "mine"))
