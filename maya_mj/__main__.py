"""``python -m maya_mj scene=highway duration=60 [skeleton=true] [video=out.mp4]``."""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from maya_mj.paths import CONF_DIR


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
    try:
        summary = run(cfg, online)
    except (RunConfigError, HDMapError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
    print(summary_json(summary))


if __name__ == "__main__":
    from maya_mj.record.cli import checked

    checked(str(CONF_DIR), "maya")  # an unknown option: one line naming the nearest
    main()
