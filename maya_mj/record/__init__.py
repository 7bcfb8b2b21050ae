"""The dataset format: TFRecord files of ``tf.train.SequenceExample``, and their manifest.

This package imports neither MuJoCo nor the simulator, so that ``seer`` (and anyone with
real driving data) can read and write the format on its own.
"""
