"""The command lines' shared checks: an option nobody knows is a one-line error that names
it and the nearest valid one, never a silent default.

- :func:`check_overrides` looks at a Hydra entry point's overrides before ``hydra.main``
  runs them: a key the composed config lacks (``+key`` included: ``++key`` is the way to
  add one on purpose), a group option that does not exist, a value of the wrong type.
- :func:`sigterm_exits` lets an entry point's cleanup run on SIGTERM, as on Ctrl-C.
- :func:`tool_config` composes a smaller tool's config (its yaml under a ``conf/tools/``,
  whose comments are its ``--help``) with the command line's overrides, in Hydra's grammar,
  and :func:`run_tool` runs the tool on it: the same options, errors and help as the
  ``hydra.main`` entry points, without a run folder or log files for a one-shot command.

It lives beside the dataset format because that is the one part of maya_mj that seer,
whose entry points use it too, may import; it needs Hydra only when called.
"""

from __future__ import annotations

import difflib
import math
import re
import signal
import sys
import threading
from collections.abc import Callable, Collection, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

HYDRA_FLAGS = {"--help", "-h", "--hydra-help", "--cfg", "-c", "--info", "-i", "--resolve",
               "--package", "-p", "--shell-completion", "-sc", "--config-path", "-cp",
               "--config-name", "-cn", "--config-dir", "-cd", "--version"}  # fmt: skip


# Hydra's run modes, which a hydra.main entry point takes besides its KEY=VALUE options.
HYDRA_MODES = {"-m", "--multirun", "-r", "--run", "--experimental-rerun"}


class UsageError(ValueError):
    """A command line that names an option the command does not take, in one line."""


def refuse_dashed(argv: list[str], flags: Collection[str] = ()) -> None:
    """Raise :class:`UsageError` for a ``--key[=value]`` that is none of ``flags``: options
    are ``key=value``, and Hydra's own parser answers a dashed one with a lexer error that
    names neither the option nor its spelling."""
    for arg in argv:
        key, has_value, value = arg.partition("=")
        if not key.startswith("-") or key in flags:
            continue
        name = key.lstrip("-").replace("-", "_")
        if has_value:
            raise UsageError(f"{arg}: options are KEY=VALUE, without dashes ({name}={value})")
        raise UsageError(f"{arg}: options are KEY=VALUE (did you mean {name}=...?); see --help")


def nearest(word: str, choices: Collection[str]) -> str:
    """``"; did you mean X?"`` for the closest of ``choices`` (its siblings first)."""
    choices = list(choices)
    parent = word.rpartition(".")[0]
    siblings = [c for c in choices if c.rpartition(".")[0] == parent]
    best = difflib.get_close_matches(word, siblings, n=1, cutoff=0.5) or difflib.get_close_matches(
        word, choices, n=1, cutoff=0.5
    )
    return f"; did you mean {best[0]}?" if best else ""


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
    if any(a in ("--help", "-h") for a in argv):
        print(entry_point_help(config_dir, config_name))
        raise SystemExit(0)
    if any(a in HYDRA_FLAGS or a.split("=")[0] in HYDRA_FLAGS for a in argv):
        return
    overrides = [a for a in argv if not a.startswith("-")]
    try:
        refuse_dashed(argv, HYDRA_MODES)
        check_overrides(config_dir, config_name, overrides)
    except UsageError as error:
        print(f"error: {error}", file=sys.stderr)
        raise SystemExit(2) from None


def entry_point_help(config_dir: str, config_name: str) -> str:
    """A ``hydra.main`` entry point's ``--help``: its yaml, whose comments document every
    key, and the choices of the config groups it uses (its defaults, or ``+GROUP=`` in its
    usage lines). Hydra's own help prints the composed values without a word of what they
    mean, and every group of the folder, other commands' too."""
    from omegaconf import OmegaConf

    root = Path(config_dir)
    text = (root / f"{config_name}.yaml").read_text().rstrip()
    defaults = OmegaConf.load(root / f"{config_name}.yaml").get("defaults") or []
    named = [next(iter(d)) for d in defaults if hasattr(d, "keys")]
    named += re.findall(r"\+(\w+)=", text)
    lines = [text, "", "# config groups (GROUP=OPTION):"]
    for group in dict.fromkeys(named):
        options = sorted(p.stem for p in (root / group).glob("*.yaml"))
        if options and not group.startswith("override"):
            lines.append(f"#   {group}: {', '.join(options)}")
    lines.append("# Hydra's flags: --cfg job (the composed config), -m (a sweep), --hydra-help")
    return "\n".join(lines)


def _quoted(value: str) -> str:
    """``value`` as one Hydra string, whatever characters a path holds."""
    if value and all(c.isalnum() or c in "/-_.+@%" for c in value):
        return value
    # Hydra unescapes backslashes only before a quote or the string's end.
    escaped = re.sub(r"(\\+)('|$)", lambda m: m.group(1) * 2 + m.group(2), value)
    return "'" + escaped.replace("'", "\\'") + "'"


def tool_overrides(
    argv: list[str], positional: str | None = None, defaults: Any = None
) -> list[str]:
    """``argv`` as Hydra overrides for a tool that runs once, whose ``defaults`` (its yaml)
    say what each key holds. A bare argument is the value of ``positional`` (``verify
    data/A``). For a key that holds a list, a comma list is a list (``real=MONA,NGSIM``,
    which ``hydra.main`` would take for a sweep). For any other key a value that Hydra's
    grammar would make a list, a sweep or an error (a path with a comma, brackets or an
    ``=`` in it, a sentence) is taken as the text it is."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.core.override_parser.types import ChoiceSweep
    from hydra.errors import HydraException
    from omegaconf import ListConfig, OmegaConf

    for arg in argv:
        key = arg.partition("=")[0]
        if key in HYDRA_FLAGS and key != arg:
            raise UsageError(f"{arg}: {key} takes no value here; see --help")
    refuse_dashed(argv)
    bare = [a for a in argv if "=" not in a and not a.startswith("~")]
    if len(bare) > (positional is not None):
        raise UsageError(f"{bare[-1]!r}: expected KEY=VALUE; see --help")
    overrides = [f"{positional}={_quoted(bare[0])}"] if bare else []
    parser = OverridesParser.create()
    for arg in argv:
        if arg in bare:
            continue
        key, _, text = arg.partition("=")
        name = key.lstrip("+~")
        default = OmegaConf.select(defaults, name, default=None) if defaults is not None else None
        holds_list = isinstance(default, ListConfig)
        try:
            (parsed,) = parser.parse_overrides([arg])
        except HydraException as error:
            if holds_list or key != name:
                raise UsageError(f"{arg}: {str(error).splitlines()[0]}") from None
            overrides.append(f"{key}={_quoted(text)}")
            continue
        value = parsed.value()
        if parsed.is_sweep_override():
            if not holds_list:
                arg = f"{key}={_quoted(text)}"
            elif isinstance(value, ChoiceSweep) and value.simple_form:
                arg = f"{key}=[{text}]"
            else:
                raise UsageError(f"{arg}: a sweep; this tool runs once (give a list: key=[a,b])")
        elif isinstance(value, list | dict) and not holds_list and isinstance(default, str):
            arg = f"{key}={_quoted(text)}"
        overrides.append(arg)
    return overrides


def tool_config(
    config_dir: str | Path, name: str, argv: list[str] | None = None, positional: str | None = None
) -> Any:
    """The config of tool ``name`` (``config_dir/name.yaml``) with ``argv``'s overrides
    (default ``sys.argv[1:]``). ``--help`` prints the yaml, whose comments document every
    option, and exits; ``--cfg`` prints the composed config and exits. A key the yaml lacks,
    a bad value or a required option (``???``) left out is a :class:`UsageError`."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    argv = [str(a) for a in (sys.argv[1:] if argv is None else argv)]
    path = Path(config_dir) / f"{name}.yaml"
    if any(a in ("--help", "-h") for a in argv):
        print(path.read_text().rstrip())
        raise SystemExit(0)
    show = "--cfg" in argv
    defaults = OmegaConf.load(path)
    overrides = tool_overrides([a for a in argv if a != "--cfg"], positional, defaults)
    check_overrides(str(config_dir), name, overrides)
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(config_dir), version_base="1.3"):
            cfg = compose(name, overrides=overrides)
    finally:
        GlobalHydra.instance().clear()
    if show:
        print(OmegaConf.to_yaml(cfg).rstrip())
        raise SystemExit(0)
    missing = sorted(OmegaConf.missing_keys(cfg))
    if missing:
        usage = path.read_text().splitlines()[0].lstrip("# ")
        raise UsageError(f"{', '.join(missing)}: required ({usage})")
    return cfg


def run_tool(
    config_dir: str | Path,
    name: str,
    body: Callable[[Any], int],
    argv: list[str] | None = None,
    positional: str | None = None,
) -> int:
    """``body(cfg)`` on :func:`tool_config`'s config; a bad command line (there, or a value
    that :func:`option` refuses in ``body``) is one ``error:`` line and exit status 2."""
    try:
        return body(tool_config(config_dir, name, argv, positional))
    except UsageError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


def option(cfg: Any, key: str, kind: type, least: float | None = None, most: float | None = None):
    """``cfg[key]`` as a ``kind`` (bool, int, float or str), or a :class:`UsageError`
    naming the key: ``true`` and ``false`` for a bool (not ``no``, which any string's truth
    would make true), a whole number for an int (12.7 is not 12), within ``least`` and
    ``most``."""
    value = cfg[key]
    text = f"{key}={value!r}"
    if kind is bool:
        if isinstance(value, bool):
            return value
        raise UsageError(f"{text}: must be true or false")
    if kind is str:
        return str(value)
    if isinstance(value, bool) or not isinstance(value, int | float):
        try:
            value = float(str(value))
        except ValueError:
            raise UsageError(f"{text}: must be a number") from None
    if not math.isfinite(value):
        raise UsageError(f"{text}: must be a finite number")
    if kind is int:
        if value != int(value):
            raise UsageError(f"{text}: must be a whole number")
        value = int(value)
    if least is not None and value < least:
        raise UsageError(f"{text}: must be at least {least:g}")
    if most is not None and value > most:
        raise UsageError(f"{text}: must be at most {most:g}")
    return kind(value)


_KIND_WORDS = {float: "a number", int: "a whole number", bool: "true or false", str: "text"}


def check_field_types(config_type: type, options: dict, prefix: str = "") -> None:
    """Refuse, by name, an option whose value is not of its dataclass field's type
    (``lane_width=wide``): a :class:`UsageError` here, not a ``TypeError`` deep in the
    model later. Numbers, whole numbers, flags and text are checked (an int is a number;
    a flag is neither); other fields are left to the dataclass's own checks."""
    import dataclasses
    import types
    import typing

    hints = typing.get_type_hints(config_type)
    for field in dataclasses.fields(config_type):
        if field.name not in options:
            continue
        value, hint = options[field.name], hints.get(field.name)
        kinds = typing.get_args(hint) if isinstance(hint, types.UnionType) else (hint,)
        if value is None and type(None) in kinds:
            continue
        kind = next((k for k in kinds if k in _KIND_WORDS), None)
        if kind is None:
            continue
        ok = (
            isinstance(value, bool)
            if kind is bool
            else isinstance(value, str)
            if kind is str
            else not isinstance(value, bool)
            and isinstance(value, int | float if kind is float else int)
        )
        if not ok:
            raise UsageError(f"{prefix}{field.name}={value!r}: must be {_KIND_WORDS[kind]}")


def _exit_on_sigterm(signum, frame) -> None:
    raise SystemExit(128 + signum)  # through the block's cleanup (a pool's, a run's), not around it


@contextmanager
def sigterm_exits() -> Iterator[None]:
    """SIGTERM as an exception in the main thread while the block runs (Python's default
    ends the process on the spot, past every ``finally``)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    before = signal.signal(signal.SIGTERM, _exit_on_sigterm)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, before)
