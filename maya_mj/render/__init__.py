"""Views of a running world: the top-down skeleton debug view and the 3D chase camera."""
