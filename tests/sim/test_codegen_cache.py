"""The compile cache never loads a library it did not compile (issue 15, item 11).

A library planted in a cache folder runs its constructor as the caller the moment it is loaded. Each test
plants a real shared library, under the exact name murkit would look up, whose constructor writes a marker
file: it must not run when the folder is not private to the caller (group/other-writable) or when the
library's content does not have the hash recorded at compile time. The fallback folder is created 0700.
"""

from __future__ import annotations

import os
import stat
import subprocess
import tempfile
from pathlib import Path

import pytest

from murkit.sim.codegen import cache
from murkit.sim.codegen.binding import CLibrary

PLANT_SOURCE = r"""
#include <stdio.h>
__attribute__((constructor)) static void planted(void) {
  FILE* f = fopen("%s", "w"); if (f) { fputs("ran", f); fclose(f); }
}
long long murkit_advance(void) { return 0; }
int murkit_outputs(void) { return 0; }
"""

#: A stand-in for generated code (any valid C): the key depends only on the text, compiler and flags.
SOURCE = "double murkit_advance(void) { return 0.0; }\nint murkit_outputs(void) { return 0; }\n"

compiler = cache.find_compiler()
pytestmark = pytest.mark.skipif(compiler is None, reason="needs a C compiler")


def _plant(folder: Path, marker: Path, tmp_path: Path) -> Path:
    """Compile the planted library to the path murkit's cache would use for SOURCE."""
    assert compiler is not None
    c_file = tmp_path / "plant.c"
    c_file.write_text(PLANT_SOURCE % marker)
    lib = folder / f"murkit_{cache.library_key(SOURCE, compiler)}.so"
    subprocess.run([compiler, "-shared", "-fPIC", str(c_file), "-o", str(lib)], check=True)
    return lib


@pytest.fixture
def private_tmp(tmp_path, monkeypatch):
    """An isolated $TMPDIR for the fallback folder."""
    tmp = tmp_path / "tmpdir"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    return tmp


def test_planted_library_in_a_world_writable_cache_folder_is_not_loaded(tmp_path, monkeypatch, private_tmp):
    """A folder others may write is not used at all: the library is compiled in the private fallback."""
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, 0o777)
    marker = tmp_path / "marker"
    lib = _plant(shared, marker, tmp_path)
    # even with a matching hash record, written by the other user
    (lib.with_suffix(".sha256")).write_text(cache._sha256(lib))
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(shared))
    assert not cache.trusted_folder(shared)
    folder = cache.cache_dir()
    assert folder is not None and folder.parent == private_tmp
    assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    path, _ = cache.compile_library(SOURCE, compiler)
    assert path.parent == folder
    with pytest.raises(OSError, match="refusing to load"):
        CLibrary(lib)
    assert not marker.exists()


def test_planted_library_with_a_wrong_hash_is_not_loaded(tmp_path, monkeypatch):
    """In the caller's own private folder, a library whose content lacks the recorded hash is recompiled."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(folder))
    assert cache.cache_dir() == folder
    assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    marker = tmp_path / "marker"
    lib = _plant(folder, marker, tmp_path)
    lib.with_suffix(".sha256").write_text("0" * 64)  # a record that does not match the content
    assert not cache.trusted_library(lib)
    with pytest.raises(OSError, match="refusing to load"):
        CLibrary(lib)
    path, seconds = cache.compile_library(SOURCE, compiler)
    assert path == lib and seconds > 0.0  # compiled afresh over the planted file
    assert cache.trusted_library(path)
    assert not marker.exists()


def test_planted_library_without_a_hash_record_is_not_loaded(tmp_path, monkeypatch):
    """No record: the library is not murkit's."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(folder))
    cache.cache_dir()
    marker = tmp_path / "marker"
    lib = _plant(folder, marker, tmp_path)
    assert not cache.trusted_library(lib)
    with pytest.raises(OSError, match="refusing to load"):
        CLibrary(lib)
    assert not marker.exists()


def test_fallback_folder_of_wrong_mode_is_refused(tmp_path, monkeypatch, private_tmp):
    """An existing $TMPDIR/murkit-codegen-<uid> that others may write is not trusted (nothing usable left)."""
    monkeypatch.setenv("MURKIT_CACHE_DIR", str(tmp_path / "file-not-folder"))
    (tmp_path / "file-not-folder").write_text("")
    fallback = private_tmp / f"murkit-codegen-{os.getuid()}"
    fallback.mkdir()
    os.chmod(fallback, 0o777)
    assert cache.cache_dir() is None
    with pytest.raises(OSError, match="no private cache folder"):
        cache.compile_library(SOURCE, compiler)
