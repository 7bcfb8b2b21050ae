"""Where the tests find the repository they check (its configs, examples, benches)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
