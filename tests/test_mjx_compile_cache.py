"""The MJX backend keeps compiled programs on disk: a second process reuses them."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from repository import ROOT

pytest.importorskip("jax")

PROBE = """
import jax, jax.numpy as jnp
events = []
jax.monitoring.register_event_listener(lambda name, **kw: events.append(name))
import maya_mj.backends.mjx
maya_mj.backends.mjx.configure_jax()
print(float(jax.jit(lambda x: jnp.sin(x) * 2.0)(1.0)))
print("hit" if "/jax/compilation_cache/cache_hits" in events else "miss")
"""


def _probe(**env: str) -> subprocess.CompletedProcess:
    environ = {k: v for k, v in os.environ.items() if not k.startswith("JAX_")}
    # Everything compiles in well under JAX's 1 s floor for caching; cache it all here.
    environ |= {"JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0", "JAX_PLATFORMS": "cpu"}
    return subprocess.run(
        [sys.executable, "-c", PROBE], cwd=ROOT, env=environ | env,
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip


def test_a_second_process_loads_the_compiled_program_from_the_cache(tmp_path):
    first = _probe(XDG_CACHE_HOME=str(tmp_path))
    second = _probe(XDG_CACHE_HOME=str(tmp_path))
    assert first.returncode == 0 and second.returncode == 0, first.stderr + second.stderr
    assert first.stdout.split() == ["1.682941969615793", "miss"]
    assert second.stdout.split() == ["1.682941969615793", "hit"]
    assert list((tmp_path / "maya_mj" / "jax").glob("jit_*-cache"))


def test_jax_own_settings_move_or_turn_off_the_cache(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    moved = _probe(XDG_CACHE_HOME=str(tmp_path / "xdg"), JAX_COMPILATION_CACHE_DIR=str(elsewhere))
    off = _probe(XDG_CACHE_HOME=str(tmp_path / "off"), JAX_ENABLE_COMPILATION_CACHE="false")
    assert moved.returncode == 0 and off.returncode == 0, moved.stderr + off.stderr
    assert list(elsewhere.glob("jit_*-cache")) and not (tmp_path / "xdg").exists()
    assert off.stdout.split()[1] == "miss" and not (tmp_path / "off").exists()


def test_a_cache_that_cannot_be_made_warns_and_the_program_still_runs(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    result = _probe(XDG_CACHE_HOME=str(blocker))
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["1.682941969615793", "miss"]
    assert "no compilation cache at" in result.stderr and str(blocker) in result.stderr
