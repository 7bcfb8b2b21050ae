"""Real recorded traffic in the dataset format: CommonRoad scenarios in, labelled shards out.

- :mod:`~maya_mj.realdata.scenario` reads CommonRoad files (``commonroad-io``) into plain
  tracks and lanelets, and stitches the consecutive windows of one recording.
- :mod:`~maya_mj.realdata.lanes` is the lanelet graph: reference lines, Frenet projection,
  which lanelet a vehicle drives in, and continuous ``s``/``d`` across lanelets.
- :mod:`~maya_mj.realdata.labels` labels intents from the motion, with documented,
  configurable thresholds.
- :mod:`~maya_mj.realdata.importer` resamples, builds the features, cuts the windows and
  writes shards and a manifest, as the generator does.

Like :mod:`maya_mj.record`, nothing here imports MuJoCo.
"""
