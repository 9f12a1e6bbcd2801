"""numba's cache directory follows kneesim's source, so stale kernels are never loaded."""

import os
import subprocess
import sys

from kneesim._cache import source_digest


def test_digest_changes_with_any_source_file(tmp_path):
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")
    first = source_digest(tmp_path)
    assert source_digest(tmp_path) == first
    (tmp_path / "sub" / "b.py").write_text("y = 3\n")
    assert source_digest(tmp_path) != first
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")
    assert source_digest(tmp_path) == first
    (tmp_path / "c.txt").write_text("not code\n")
    assert source_digest(tmp_path) == first


def run_python(code, env):
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, check=True).stdout.strip()  # fmt: skip


def test_importing_kneesim_points_numba_at_the_source_keyed_directory(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    code = "import kneesim, numba; print(numba.config.CACHE_DIR)"
    assert run_python(code, env) == str(tmp_path / "kneesim" / f"numba-{source_digest()}")
    # numba imported first: still redirected
    code = "import numba, kneesim; print(numba.config.CACHE_DIR)"
    assert run_python(code, env) == str(tmp_path / "kneesim" / f"numba-{source_digest()}")


def test_a_user_cache_directory_is_respected(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "mine")}
    code = "import kneesim, numba; print(numba.config.CACHE_DIR)"
    assert run_python(code, env) == str(tmp_path / "mine")
