"""The repository's folders, found from this file (seer imports nothing of maya_mj but
the dataset format)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CONF_DIR = ROOT / "conf"
DOCS_DIR = ROOT / "docs"
