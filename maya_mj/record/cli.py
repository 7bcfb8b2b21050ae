"""The command lines' shared checks: an option nobody knows is a one-line error that names
it and the nearest valid one, never a silent default.

- :func:`check_overrides` looks at a Hydra entry point's overrides before ``hydra.main``
  runs them: a key the composed config lacks (``+key`` included: ``++key`` is the way to
  add one on purpose), a group option that does not exist, a value of the wrong type.
- :func:`key_values` parses the ``KEY=VALUE`` arguments of the smaller tools against the
  keys they take, with ``--help``.

It lives beside the dataset format because that is the one part of maya_mj that seer,
whose entry points use it too, may import; it needs Hydra only when called.
"""

from __future__ import annotations

import difflib
import sys
from collections.abc import Collection

HYDRA_FLAGS = {"--help", "-h", "--hydra-help", "--cfg", "-c", "--info", "-i", "--resolve",
               "--package", "-p", "--shell-completion", "-sc", "--config-path", "-cp",
               "--config-name", "-cn", "--config-dir", "-cd", "--version"}  # fmt: skip


class UsageError(ValueError):
    """A command line that names an option the command does not take, in one line."""


def nearest(word: str, choices: Collection[str]) -> str:
    """``"; did you mean X?"`` for the closest of ``choices`` (its siblings first)."""
    choices = list(choices)
    parent = word.rpartition(".")[0]
    siblings = [c for c in choices if c.rpartition(".")[0] == parent]
    best = difflib.get_close_matches(word, siblings, n=1, cutoff=0.5) or difflib.get_close_matches(
        word, choices, n=1, cutoff=0.5
    )
    return f"; did you mean {best[0]}?" if best else ""


def key_values(argv: list[str], known: Collection[str], usage: str) -> dict[str, str]:
    """The ``KEY=VALUE`` arguments of ``argv``, every key one of ``known``. ``--help``
    prints ``usage`` and exits; any other argument is a :class:`UsageError`."""
    if any(a in ("--help", "-h") for a in argv):
        print(usage)
        raise SystemExit(0)
    out = {}
    for arg in argv:
        key, sep, value = arg.partition("=")
        if not sep:
            raise UsageError(f"{arg!r}: expected KEY=VALUE ({usage.splitlines()[0]})")
        if key not in known:
            have = f"have {', '.join(known)}" if known else "it takes none"
            raise UsageError(f"{key}: not an option{nearest(key, known)} ({have})")
        out[key] = value
    return out


def options(argv: list[str] | None, known: Collection[str], usage: str) -> dict[str, str] | None:
    """:func:`key_values` of ``argv`` (default ``sys.argv[1:]``) for a tool's ``main``: a
    bad argument is printed as one ``error:`` line, and None returned (exit 2)."""
    try:
        return key_values(list(sys.argv[1:] if argv is None else argv), known, usage)
    except UsageError as error:
        print(f"error: {error}", file=sys.stderr)
        return None


def _keys(tree: dict, prefix: str = "") -> list[str]:
    """Every key of a nested dict, dotted (``trainer.max_epochs``)."""
    out = []
    for key, child in tree.items():
        out.append(f"{prefix}{key}")
        if isinstance(child, dict):
            out += _keys(child, f"{prefix}{key}.")
    return out


def _groups(loader, parent: str = "") -> dict[str, list[str]]:
    from hydra.core.object_type import ObjectType

    found = {}
    for name in loader.list_groups(parent):
        group = f"{parent}/{name}" if parent else name
        if group.startswith("hydra"):
            continue
        found[group] = loader.get_group_options(group, ObjectType.CONFIG)
        found.update(_groups(loader, group))
    return found


def check_overrides(config_dir: str, config_name: str, overrides: list[str]) -> None:
    """Raise :class:`UsageError` for an override that Hydra would refuse, that names no
    key of the composed config, or whose value the config's type refuses."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
    except HydraException as error:
        raise UsageError(str(error).splitlines()[0]) from None
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=config_dir, version_base="1.3"):
            groups = _groups(GlobalHydra.instance().config_loader())
            selections = []
            for o in parsed:
                key = o.key_or_group
                if key.split(".")[0].split("/")[0] == "hydra" or key not in groups:
                    continue
                choices = list(o.sweep_string_iterator()) if o.is_sweep_override() else [o.value()]
                if not o.is_delete():
                    for choice in map(str, choices):
                        if choice not in groups[key]:
                            raise UsageError(
                                f"{key}={choice}: no such {key}{nearest(choice, groups[key])} "
                                f"(have {', '.join(groups[key])})"
                            )
                    selections.append(f"{o.get_key_element()}={choices[0]}")
                else:
                    selections.append(o.input_line)
            base = compose(config_name, overrides=selections)
            known = _keys(OmegaConf.to_container(base, resolve=False))
            for o in parsed:
                key = o.key_or_group
                if key in groups or key.split(".")[0].split("/")[0] == "hydra" or o.is_force_add():
                    continue
                if key not in known:
                    raise UsageError(f"{key}: not an option{nearest(key, known)}")
                if o.is_add():
                    raise UsageError(f"+{key}: {key} is an option already; drop the +")
            if not any(o.is_sweep_override() for o in parsed):
                compose(config_name, overrides=overrides)  # the values, against their types
    except UsageError:
        raise
    except (HydraException, OmegaConfBaseException) as error:
        cause = error.__cause__ or error
        text = str(getattr(cause, "msg", None) or cause).strip().splitlines()
        raise UsageError(text[0] if text else type(error).__name__) from None
    finally:
        GlobalHydra.instance().clear()


def checked(config_dir: str, config_name: str, argv: list[str] | None = None) -> None:
    """Check ``argv`` (default ``sys.argv[1:]``) as :func:`check_overrides` does, before a
    ``hydra.main`` entry point runs; on a bad one print it in one line and exit 2. Hydra's
    own flags (``--help``, ``--cfg`` ...) pass through unchecked."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a in HYDRA_FLAGS or a.split("=")[0] in HYDRA_FLAGS for a in argv):
        return
    overrides = [a for a in argv if not a.startswith("-")]
    try:
        check_overrides(config_dir, config_name, overrides)
    except UsageError as error:
        print(f"error: {error}", file=sys.stderr)
        raise SystemExit(2) from None
