"""Batch data collection: episodes of traffic, windowed into labelled sequences, in shards."""
