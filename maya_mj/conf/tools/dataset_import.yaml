# usage: python -m maya_mj.dataset import-commonroad DIR out=OUT [rate_hz=5] [seq_len=12] [labels.FIELD=VALUE ...]
# Real recordings (CommonRoad scenario files) into a dataset folder of our schema, with
# whole tracks for event scoring (maya_mj.realdata.importer.ImportConfig).

source: ???            # a CommonRoad .xml file or a folder of them (also the first bare argument)
out: ???               # the dataset folder to write
rate_hz: 5.0           # frames per second (the recording's rate or below)
seq_len: 12            # frames per window
test_fraction: 0.5     # share of the tracks in the test split
name: ""               # the dataset's name (default: the source's)
shard_sequences: 4000  # windows per shard file
max_gap_s: 0.5         # a longer gap in a track's states splits it
overwrite: false       # replace an existing dataset at OUT (never a folder of other files)
workers: null          # processes that read the files and place the tracks (null: all cores)
# The labelling rule's thresholds (maya_mj.realdata.labels.LabelRules; a test keeps them
# in step with its defaults).
labels:
  smoothing_s: 1.0                # s, centred moving average before differentiating
  onset_lateral_speed: 0.25       # m/s toward the new lane: where a change starts and ends
  keep_lateral_speed: 0.1         # m/s toward it that a change keeps up between the two
  max_half_duration_s: 5.0        # s at most before and after the crossing
  min_lateral_displacement: 1.0   # m toward the new lane over the labelled span
  min_stay_s: 1.0                 # s in the new lane before any lanelet switch back
  edge_offset: 0.75               # m off the centre at a track's end: a change shown in part
  speed_change_accel: 1.0         # m/s², a change of speed starts (the planner's)
  speed_change_exit: 0.5          # m/s², and ends
  stop_speed: 0.5                 # m/s, standing
  stop_braking: 0.3               # m/s² of deceleration before standing that is a stop
  stop_horizon_s: 5.0             # s at most of braking labelled stop
