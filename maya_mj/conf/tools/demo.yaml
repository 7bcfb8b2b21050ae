# usage: python -m maya_mj.bridge.demo [pictures=DIR]   (what make demo runs)
# The main job end to end on a small default: test drives, a scene, a dataset, training,
# the table, export, inference, seer online, and the model on a real recording.
pictures: outputs/demo     # where the stills, plots and video go; make docs: pictures=docs
