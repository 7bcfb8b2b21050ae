# @package _global_
# The paper's highway (its Table 1 options). Override any of them on the command line,
# e.g. `python -m maya_mj scene=highway num_lane_left=2 lane_width=3.75 road_width=30`.
scene_name: highway
num_lane_left: 3
num_lane_right: 3
lane_width: 6.5            # m
road_width: 45.0           # m, both carriageways, the median and the shoulders
road_length: 1000.0        # m
num_lanes_segments: 31     # road polygons per lane
speed_limit: 33.3          # m/s (120 km/h)
shoulder: 1.5              # m outside each outer lane
curve_amplitude: 0.0       # m of lateral sway of the centre line: gentle curves when > 0
curve_wavelength: 1000.0   # m
entrance_at: 200.0         # m along the road where the acceleration lane starts
entrance_length: 180.0     # m
exit_at: 650.0             # m where the deceleration lane starts
exit_length: 150.0         # m
ramp_length: 160.0         # m of curved ramp outside the road
ramp_speed_limit: 22.2     # m/s (80 km/h)
