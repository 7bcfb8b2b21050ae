# usage: python -m maya_mj.bridge.demo   (what make demo runs; no options)
# The main job end to end on a small default: test drives, a scene, a dataset, training,
# the table, export, inference, seer online, and the model on a real recording.
