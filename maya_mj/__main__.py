"""``python -m maya_mj scene=highway duration=60 [skeleton=true] [video=out.mp4]``.

The paper runs its simulator as a Unity binary, ``maya -batchmode --log_frequency 20``;
those spellings work here too (:func:`paper_spellings` rewrites them into Hydra's
``key=value`` before Hydra reads the command line), so its command lines can be pasted.
"""

from __future__ import annotations

import sys
from collections.abc import Collection

import hydra
from omegaconf import DictConfig

from maya_mj.paths import CONF_DIR

# The paper's switches, written with one dash as Unity's own are.
PAPER_SWITCHES = {"-batchmode": "batchmode=true", "-nographics": "nographics=true"}
# Hydra's own flags pass through as they are (record.cli.HYDRA_FLAGS, and those that run).
PASS_THROUGH = {"--run", "-r", "--multirun", "-m", "--experimental-rerun"}


def top_level_options(config_dir: str = str(CONF_DIR), name: str = "maya") -> set[str]:
    """The keys a ``--key`` may name: the config's top level with any scene laid over it
    (a scene's options are top-level keys too), and its groups (``--scene urban``). Which
    key the chosen scene lacks is left to the overrides' own check, which names it."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.object_type import ObjectType

    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=config_dir, version_base="1.3"):
            loader = GlobalHydra.instance().config_loader()
            keys: set[str] = set()
            for scene in loader.get_group_options("scene", ObjectType.CONFIG):
                cfg = compose(name, overrides=[f"scene={scene}"], return_hydra_config=True)
                keys.update(map(str, cfg.keys()))
                keys.update(g for g in cfg.hydra.runtime.choices if not g.startswith("hydra"))
    finally:
        GlobalHydra.instance().clear()
    return keys - {"hydra"}


def paper_spellings(argv: list[str], known: Collection[str]) -> list[str]:
    """``argv`` with the paper's spellings as Hydra overrides: ``--key value`` and
    ``--key=value`` for a top-level key in ``known`` become ``key=value`` (the value in
    Hydra's grammar, as after ``key=``); ``-batchmode`` and ``-nographics`` become
    ``batchmode=true`` and ``nographics=true``. Hydra's flags and plain overrides pass
    through. Any other dashed word is a :class:`~maya_mj.record.cli.UsageError` that
    names it, so that a mistyped option fails in one line rather than in Hydra's usage."""
    from maya_mj.record.cli import HYDRA_FLAGS, UsageError, nearest

    out: list[str] = []
    words = iter(argv)
    for word in words:
        flag, equals, value = word.partition("=")
        if not word.startswith("-") or flag in HYDRA_FLAGS | PASS_THROUGH:
            out.append(word)
        elif word in PAPER_SWITCHES:
            out.append(PAPER_SWITCHES[word])
        elif flag.startswith("--") and flag[2:] in known:
            if not equals:
                value = next(words, None)
                if value is None or _not_a_value(value, known):
                    raise UsageError(f"{flag}: needs a value ({flag} VALUE or {flag}=VALUE)")
            out.append(f"{flag[2:]}={value}")
        else:
            spellings = [f"--{k}" for k in known] + list(PAPER_SWITCHES)
            raise UsageError(f"{flag}: not an option{nearest(flag, spellings)}")
    return out


def _not_a_value(word: str, known: Collection[str]) -> bool:
    """Whether the word after a ``--key`` is the next option rather than its value: a
    ``--flag``, a paper switch, or an override of a known key (``duration=1``)."""
    key = word.partition("=")[0].lstrip("+~").split(".")[0]
    return word.startswith("--") or word in PAPER_SWITCHES or ("=" in word and key in known)


@hydra.main(config_path=str(CONF_DIR), config_name="maya", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from maya_mj.render.offscreen import use_offscreen_gl

    use_offscreen_gl()  # before anything below imports mujoco
    from maya_mj.runner import RunConfigError, run, summary_json
    from maya_mj.world.hd_map import HDMapError

    online = None
    if cfg.get("predict"):  # seer in the loop: the bridge, loaded only when asked for
        from maya_mj.bridge.online import from_config

        online = from_config(cfg)
    from maya_mj.record.cli import sigterm_exits

    try:
        with sigterm_exits():  # a SIGTERM, as a Ctrl-C, runs the run's cleanup first
            summary = run(cfg, online)
    except (RunConfigError, HDMapError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
    except (KeyboardInterrupt, SystemExit) as stop:
        # The run's own cleanup has run: a video being written is dropped, ports closed.
        print(
            "stopped: its video and frame are not written (dumps so far are kept)", file=sys.stderr
        )
        sys.exit(130 if isinstance(stop, KeyboardInterrupt) else stop.code)
    print(summary_json(summary))


if __name__ == "__main__":
    from maya_mj.record.cli import UsageError, checked

    if any(word.startswith("-") for word in sys.argv[1:]):  # only then is Hydra composed
        try:
            sys.argv[1:] = paper_spellings(sys.argv[1:], top_level_options())
        except UsageError as error:
            print(f"error: {error}", file=sys.stderr)
            raise SystemExit(2) from None
    checked(str(CONF_DIR), "maya")  # an unknown option: one line naming the nearest
    main()
