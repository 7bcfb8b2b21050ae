"""Where seer's Hydra configs live: inside the package (seer imports nothing of maya_mj but
the dataset format, and an installed wheel has them as a checkout does)."""

from pathlib import Path

CONF_DIR = Path(__file__).resolve().parent / "conf"  # train.yaml, model/, experiment/...
TOOLS_DIR = CONF_DIR / "tools"  # the smaller tools' options: export.yaml, evaluate.yaml...
