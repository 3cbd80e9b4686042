"""The kernel cache folder (core/jit.py): keyed on a hash of the package's sources, an explicit
NUMBA_CACHE_DIR wins, an unwritable folder falls back with one warning, stale folders go."""

import os
import subprocess
import sys
import time

from cellworld_ros.core import jit

#: Prints the folder the package chose and its source hash, after running a kernel (which must
#: work either way); argv[1], if given, is the temporary folder.
_CHOOSE = """
import sys, tempfile
if len(sys.argv) > 1:
    tempfile.tempdir = sys.argv[1]
from cellworld_ros.core import jit
print(jit.CACHE_DIR, jit.source_hash())  # at once: others may edit the sources meanwhile
import numpy as np
from cellworld_ros.core import World, state_hash
state_hash(World.fresh(np.zeros((8, 8, 8), np.uint8), 2))
"""


def choose(*temporary, **env: str) -> tuple[str, str, str]:
    """In a fresh process: the folder chosen, the sources' hash there (others may edit the
    sources meanwhile) and what it wrote to stderr."""
    base = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    result = subprocess.run([sys.executable, "-c", _CHOOSE, *map(str, temporary)],
                            env={**base, **env}, capture_output=True, text=True, timeout=300,
                            check=True)
    chosen, key = result.stdout.split()[:2]
    return chosen, key, result.stderr


def test_the_hash_changes_with_any_source_name_or_content(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")
    first = jit.source_hash(tmp_path)
    assert jit.source_hash(tmp_path) == first
    (tmp_path / "sub" / "b.py").write_text("y = 3\n")  # same size, the content differs
    second = jit.source_hash(tmp_path)
    assert second != first
    (tmp_path / "sub" / "b.py").rename(tmp_path / "sub" / "c.py")
    assert jit.source_hash(tmp_path) not in (first, second)
    (tmp_path / "notes.txt").write_text("not a source")
    assert len({jit.source_hash(tmp_path), jit.source_hash(tmp_path)}) == 1


def test_by_default_the_folder_is_keyed_on_the_sources():
    chosen, key, _ = choose()
    assert chosen == str(jit.default_cache_base() / key)


def test_an_explicit_cache_dir_wins(tmp_path):
    chosen, _, stderr = choose(NUMBA_CACHE_DIR=str(tmp_path / "mine"))
    assert chosen == str(tmp_path / "mine")
    assert any((tmp_path / "mine").rglob("*.nbi")), "nothing cached in the folder given"
    assert "not writable" not in stderr


def test_an_unwritable_folder_falls_back_to_the_temporary_folder_with_one_warning(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")  # a folder below a file cannot be made, not even by root
    temporary = tmp_path / "tmp"
    temporary.mkdir()
    chosen, key, stderr = choose(temporary, NUMBA_CACHE_DIR=str(blocker / "cache"))
    assert chosen.startswith(str(temporary)) and chosen.endswith(key)
    assert any(temporary.rglob("*.nbi")), "the fallback folder holds no cached kernel"
    warnings = [line for line in stderr.splitlines() if "not writable" in line]
    assert len(warnings) == 1 and str(blocker / "cache") in warnings[0], stderr


def test_with_no_writable_folder_kernels_run_uncached_with_one_warning(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    chosen, _, stderr = choose(blocker / "tmp", NUMBA_CACHE_DIR=str(blocker / "cache"))
    assert chosen == "None"
    warnings = [line for line in stderr.splitlines() if "not writable" in line]
    assert len(warnings) == 1 and "compiled afresh" in warnings[0], stderr


def test_folders_of_other_sources_unused_for_days_are_pruned(tmp_path):
    keep, recent, stale = (tmp_path / name for name in ("0" * 16, "1" * 16, "2" * 16))
    other = tmp_path / "not-a-hash"
    for folder in (keep, recent, stale, other):
        folder.mkdir()
    old = time.time() - jit.STALE_CACHE_S - 60
    for folder in (keep, stale, other):
        os.utime(folder, (old, old))
    jit._prune(tmp_path, keep)
    assert keep.is_dir() and recent.is_dir() and other.is_dir()
    assert not stale.exists()
