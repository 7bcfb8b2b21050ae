"""The world: the HD map (lanes, markers, roads, traffic lights) and the scenes built on it."""
