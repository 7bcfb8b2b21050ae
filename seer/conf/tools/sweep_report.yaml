# usage: python -m seer.sweep_report DIR   (or sweep=DIR)
# One Markdown table of every run of a Hydra sweep (each run's summary.json), best first,
# printed and written to DIR/sweep_report.md and .json.

sweep: ???        # the sweep's folder (multirun/train/<date>/<time>)
