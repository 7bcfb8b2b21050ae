"""Where the simulator's configuration and assets live: inside the package, so that an
installed wheel has them as a checkout does. Outputs never go here: every command writes
under the working directory (or where it is told)."""

from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
CONF_DIR = PACKAGE_DIR / "conf"  # Hydra configs: maya.yaml, generate.yaml, scene/, vehicle/...
ASSETS_DIR = PACKAGE_DIR / "assets"  # the MJCF vehicles
TOOLS_DIR = CONF_DIR / "tools"  # the smaller tools' options: report.yaml, dataset_verify.yaml...
