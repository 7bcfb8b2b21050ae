"""The layers import in one direction (docs/ARCHITECTURE.md): the simulator's core knows
nothing of seer, seer knows only the dataset format, and where the two meet is the bridge.

Every import of the project's own modules, module-level *and* inside functions, is checked
against LAYERS; the module graph (function-level imports included) must have no cycle.
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

from repository import ROOT

OWN = ("maya_mj", "seer")

CORE = (
    "maya_mj.world",
    "maya_mj.vehicle",
    "maya_mj.traffic",
    "maya_mj.sim",
    "maya_mj.sensors",
    "maya_mj.io",
    "maya_mj.record",
    "maya_mj.backends",
    "maya_mj.generation",
    "maya_mj.realdata",
    "maya_mj.render",
    "maya_mj.paths",
    "maya_mj.numba_cache",
    "maya_mj.typed_call",
    "maya_mj.observation",
    "maya_mj.runner",
    "maya_mj.dataset",
    "maya_mj.generate",
)
# source prefix -> the prefixes it may import (its own prefix is always allowed)
LAYERS = {
    "maya_mj.record": ("maya_mj.record",),  # the dataset format: nothing else
    "maya_mj.realdata": ("maya_mj.record", "maya_mj.paths"),  # paths: where the configs lie
    **{p: CORE for p in CORE if p not in ("maya_mj.record", "maya_mj.realdata")},
    "seer": ("seer", "maya_mj.record"),
    # the bridge takes models through the exported-model contract (seer.infer) only...
    "maya_mj.bridge": CORE + ("maya_mj.bridge", "seer.infer", "seer.results"),
    # ...but the demo runs the whole pipeline: it trains, exports and evaluates
    "maya_mj.bridge.demo": CORE + ("maya_mj.bridge", "seer"),
    "maya_mj.__main__": CORE + ("maya_mj.bridge",),
    "maya_mj": (),  # maya_mj/__init__.py imports nothing
}
# third-party packages a layer must not import at all
FORBIDDEN = {
    "seer": ("mujoco", "jax", "numba", "cv2", "gymnasium", "ray", "commonroad"),
    "maya_mj.record": ("mujoco", "jax", "numba", "torch", "lightning"),
    # every import of maya_mj.record runs maya_mj/__init__.py: it stays light
    "maya_mj": ("mujoco", "jax", "numba", "torch", "lightning", "cv2", "hydra"),
}
for p in CORE + ("maya_mj.bridge", "maya_mj.__main__"):
    FORBIDDEN.setdefault(p, ("torch", "lightning", "torchmetrics", "onnx", "onnxruntime"))


def _under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def _rule(module: str, table: dict) -> str | None:
    hits = [p for p in table if _under(module, p) and (p != "maya_mj" or module == p)]
    return max(hits, key=len) if hits else None


def _modules(root: Path = ROOT) -> dict[str, Path]:
    out = {}
    for top in OWN:
        for path in (root / top).rglob("*.py"):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


def imports(root: Path = ROOT) -> list[tuple[str, int, str]]:
    """(module, line, imported module) for every import statement, at any depth."""
    modules = _modules(root)
    found = []
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found += [(name, node.lineno, a.name) for a in node.names]
            elif (
                isinstance(node, ast.Call)
                and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module"
                and node.args
                and isinstance(node.args[0], ast.Constant)
                and str(node.args[0].value).split(".")[0] in OWN
            ):  # importlib.import_module("maya_mj...") is an import too
                found.append((name, node.lineno, str(node.args[0].value)))
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(up + ([node.module] if node.module else []))
                subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in modules]
                found += [(name, node.lineno, t) for t in (subs or [base])]
    return found


def violations(root: Path = ROOT) -> list[str]:
    bad = []
    for module, line, target in imports(root):
        top = target.split(".")[0]
        forbidden = FORBIDDEN.get(_rule(module, FORBIDDEN) or "", ())
        if top in forbidden:
            bad.append(f"{module}:{line} imports {target}")
        if top not in OWN:
            continue
        rule = _rule(module, LAYERS)
        if rule is None:
            bad.append(f"{module}:{line}: in no layer (imports {target})")
            continue
        allowed = LAYERS[rule] + (rule,)
        if target != "maya_mj" and not any(_under(target, p) for p in allowed):
            bad.append(f"{module}:{line} imports {target}")
    return bad


def cycles(root: Path = ROOT) -> list[list[str]]:
    modules = set(_modules(root))
    graph: dict[str, set[str]] = {}
    for module, _, target in imports(root):
        while target and target not in modules:
            target = target.rpartition(".")[0]
        if target and target != module:
            graph.setdefault(module, set()).add(target)
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(n):
        index[n] = low[n] = len(index)
        stack.append(n)
        on.add(n)
        for m in graph.get(n, ()):
            if m not in index:
                visit(m)
                low[n] = min(low[n], low[m])
            elif m in on:
                low[n] = min(low[n], index[m])
        if low[n] == index[n]:
            comp = []
            while not comp or comp[-1] != n:
                comp.append(stack.pop())
                on.discard(comp[-1])
            if len(comp) > 1:
                out.append(sorted(comp))

    for n in sorted(graph):
        if n not in index:
            visit(n)
    return out


def test_imports_follow_the_layers():
    assert violations() == []


def test_no_import_cycles_even_through_function_level_imports():
    assert cycles() == []


def test_the_exported_model_loads_without_training_or_the_simulator():
    probe = (
        "import sys, seer.infer; heavy = ('lightning', 'torchmetrics', 'mujoco', 'jax', "
        "'crc32c', 'google.protobuf', 'maya_mj'); print([m for m in heavy if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT)
    assert out.stdout.strip() == "[]", out.stderr


if __name__ == "__main__":
    root = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT
    print("\n".join(violations(root)) or "no violations")
    print(cycles(root) or "no cycles")


def test_the_bridge_reaches_seer_only_through_the_exported_model():
    """The bridge may import seer.infer and seer.results, and through them nothing of
    training: no Lightning, no seer.module (a transitive check, beside the direct one)."""
    probe = (
        "import sys, maya_mj.bridge.online, maya_mj.bridge.report, maya_mj.bridge.score; "
        "print([m for m in ('lightning', 'torchmetrics', 'seer.module', 'seer.train', "
        "'seer.data') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_importing_the_packages_changes_no_global_state():
    """No environment variable and no JAX setting changes on import: the process that
    renders or runs MJX chooses those (maya_mj.render.offscreen, backends.mjx.configure_jax)."""
    probe = (
        "import os, json, jax; before = dict(os.environ); "  # jax sets its own on import
        "import maya_mj, maya_mj.sim, maya_mj.generate, maya_mj.backends.mjx.world, seer.infer; "
        "changed = sorted(k for k in set(before) | set(os.environ) "
        "if before.get(k) != os.environ.get(k)); "
        "print(json.dumps([changed, bool(jax.config.jax_enable_x64)]))"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env = {k: v for k, v in env.items() if not k.startswith("JAX_")}
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT, env=env
    )
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1]) == [[], False]
