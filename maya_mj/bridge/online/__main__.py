"""``python -m maya_mj.bridge.online``."""

from maya_mj.bridge.online.cli import main

raise SystemExit(main())
