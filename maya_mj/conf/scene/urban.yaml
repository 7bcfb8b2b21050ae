# @package _global_
# A grid of signalised intersections with two-way multi-lane streets; unprotected left
# turns yield to oncoming traffic; the streets end in turning bulbs for U-turns.
scene_name: urban
intersections_x: 2
intersections_y: 2
block_length: 160.0        # m between intersection centres
approach_length: 120.0     # m of street beyond the outer intersections
lanes_per_direction: 2
lane_width: 3.5            # m
speed_limit: 13.9          # m/s (50 km/h)
corner_clearance: 8.0      # m from the outer lane to the edge of the intersection box
green: 22.0                # s
yellow: 3.5                # s
all_red: 2.0               # s
green_wave: 0.0            # s of signal offset per block along x
bulb_radius: 9.0           # m, radius of the U-turn path
