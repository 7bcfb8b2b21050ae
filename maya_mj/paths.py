"""Where the repository's configuration and assets live, wherever the code is run from."""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CONF_DIR = ROOT / "conf"
ASSETS_DIR = ROOT / "assets"
DOCS_DIR = ROOT / "docs"
